# expect: {dir}/task-beta-negative.yaml:12:5: parameter `beta` of filter `ds`: -0.3 is out of range (0, 4) [1]
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  depth_m: 0.02
filter:
  plugin: ds
  params:
    beta: -0.3
