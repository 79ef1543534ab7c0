# expect: {dir}/task-unknown-policy.yaml:10:3: unknown policy plugin `transformer`; 
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  depth_m: 0.02
policy:
  backend: transformer
