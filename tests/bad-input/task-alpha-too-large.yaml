# expect: {dir}/task-alpha-too-large.yaml:11:12: parameter `alpha` of filter `ds`: 2.5 is out of range (0, 2) [1]
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  depth_m: 0.02
filter:
  plugin: ds
  params: {alpha: 2.5}
