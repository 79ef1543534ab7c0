name: cuboid-policy-expert
description: >
  The expert skill as a policy backend: the diffusion tree (approach, contact, policy_insert)
  with `policy.backend: expert`; swap in a diffusion backend by changing that one value.
driver:
  plugin: mujoco
object: ../objects/cuboid.yaml
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ../diffusion-insertion.yaml
policy:
  backend: expert
  rate_hz: 1000
  params:
    rate_hz: 1000
    push_n: 10
success:
  depth_m: 0.02
time_limit_s: 15
trials: 10
