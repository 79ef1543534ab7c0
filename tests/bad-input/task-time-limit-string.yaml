# expect: {dir}/task-time-limit-string.yaml:9:15: time_limit_s: invalid type: string "fifteen", expected f64
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  depth_m: 0.02
time_limit_s: fifteen
