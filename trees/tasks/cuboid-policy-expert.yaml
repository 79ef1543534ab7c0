name: cuboid-policy-expert
description: >
  The expert skill as a policy backend: the paper's tree shape (approach, contact, policy_insert)
  with `policy.backend: expert`; swap in a diffusion backend by changing that one value.
driver:
  plugin: mujoco
object: ../objects/cuboid.yaml
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ../expert-policy-insertion.yaml
policy:
  backend: expert
  rate_hz: 1000
  params:
    rate_hz: 1000
    push_n: 10
success:
  depth_m: 0.02
time_limit_s: 15
seed: 100000                   # evaluation seeds (hole poses) start at 100,000; `collect` uses 0.. (--seed), `optimize` 1000..
trials: 10
