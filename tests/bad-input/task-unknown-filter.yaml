# expect: {dir}/task-unknown-filter.yaml:10:3: unknown filter plugin `kalman`; 
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  depth_m: 0.02
filter:
  plugin: kalman
