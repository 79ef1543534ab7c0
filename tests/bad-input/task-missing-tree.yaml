# expect: {dir}/task-missing-tree.yaml:2:1: missing field `tree`
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0, 0.1]
success:
  depth_m: 0.02
