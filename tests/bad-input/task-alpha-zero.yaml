# expect: {dir}/task-alpha-zero.yaml:12:5: parameter `alpha` of filter `ds`: 0 is out of range (0, 2) [1]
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
    alpha: 0.0
