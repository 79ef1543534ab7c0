name: force-tracking-point-mass
description: >
  The two example plugins on the point-mass driver (doc/plugins.md, section 5): approach to 5 mm
  above the hole, then policy_insert with the force_tracking policy through the low_pass filter.
  policy_insert has no stiffness along the hole axis, so only the policy's push moves the peg into
  the hole (3 cm deep; success at 2.5 cm). The library paths hold for a folder with both crates
  side by side, each built with `cargo build`.
plugins:
  - ../target/debug/libtacdiff_example_policy.so
  - ../../example-filter/target/debug/libtacdiff_example_filter.so
driver:
  plugin: point_mass
  params:
    hole_width_m: 0.004
    hole_depth_m: 0.03
    perturbation_m: 0.001
    start_height_m: 0.05
hole:
  position_m: [0.5, 0.0, 0.1]
tree: tree.yaml
policy:
  backend: force_tracking
  params: {target_force_n: 6, max_force_n: 10, rate_hz: 100}
  rate_hz: 100
filter:
  plugin: low_pass
  params: {time_constant_s: 0.01}
success:
  depth_m: 0.025
time_limit_s: 1.5
trials: 1
