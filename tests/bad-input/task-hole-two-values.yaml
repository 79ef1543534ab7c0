# expect: {dir}/task-hole-two-values.yaml:5:15: hole.position_m: invalid length 2, expected an array of length 3
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0]
tree: ok-tree.yaml
success:
  depth_m: 0.02
