# expect: {dir}/task-driver-param-type.yaml:5:5: parameter `mass_kg` of driver `point_mass`: expected number, got a string
driver:
  plugin: point_mass
  params:
    mass_kg: heavy
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  depth_m: 0.02
