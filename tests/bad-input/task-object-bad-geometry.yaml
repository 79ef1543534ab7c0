# expect: {dir}/objects/negative-size.yaml:6:3: field `profile.size_x_m`: must be a number in (0, 0.5], got -0.035
driver:
  plugin: mujoco
object: objects/negative-size.yaml
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  depth_m: 0.02
