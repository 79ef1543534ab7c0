# expect: {dir}/task-object-device.yaml:9:1: object file /dev/zero: is a character device, not a regular file
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  depth_m: 0.02
object: /dev/zero
