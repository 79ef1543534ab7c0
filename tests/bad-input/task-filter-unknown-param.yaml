# expect: {dir}/task-filter-unknown-param.yaml:12:5: unknown parameter `gamma` for filter `ds`; expected one of: alpha, beta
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
    gamma: 1.0
