# expect: {dir}/task-time-limit-too-long.yaml:9:1: time_limit_s must be at most 600 s (ten minutes), got 100000
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  depth_m: 0.02
time_limit_s: 1e5
