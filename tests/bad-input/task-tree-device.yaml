# expect: {dir}/task-tree-device.yaml:6:1: tree file /dev/zero: is a character device, not a regular file
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0, 0.1]
tree: /dev/zero
success:
  depth_m: 0.02
