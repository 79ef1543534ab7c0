# expect: {dir}/task-object-not-found.yaml:9:1: object file {dir}/objects/unobtainium.yaml not found
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  depth_m: 0.02
object: objects/unobtainium.yaml
