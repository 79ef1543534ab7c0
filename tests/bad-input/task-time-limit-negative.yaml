# expect: {dir}/task-time-limit-negative.yaml:9:1: time_limit_s must be a positive number of seconds, got -1
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  depth_m: 0.02
time_limit_s: -1
