# expect: {dir}/task-driver-param-nan.yaml:5:5: parameter `mass_kg` of driver `point_mass`: must be a finite number, got NaN
driver:
  plugin: point_mass
  params:
    mass_kg: .nan
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  depth_m: 0.02
