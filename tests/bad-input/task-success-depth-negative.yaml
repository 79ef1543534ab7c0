# expect: {dir}/task-success-depth-negative.yaml:8:3: success.depth_m must be a depth in metres in (0, 0.5], got -1e308
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  depth_m: -1e308
