# expect: {dir}/task-success-missing-depth.yaml:8:3: success: missing field `depth_m`
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  tolerance: [0.01, 0.01, 0.002, 0.05, 0.05, 0.05]
