# expect: {dir}/task-tolerance-negative.yaml:9:3: success.tolerance must be six finite, non-negative values (m x3, rad x3)
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  depth_m: 0.02
  tolerance: [0.01, 0.01, -0.002, 0.05, 0.05, 0.05]
