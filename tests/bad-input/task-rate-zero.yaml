# expect: {dir}/task-rate-zero.yaml:11:3: policy.rate_hz must be a positive rate in Hz, got 0
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  depth_m: 0.02
policy:
  backend: native
  rate_hz: 0
