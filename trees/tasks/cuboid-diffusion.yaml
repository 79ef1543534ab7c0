name: cuboid-diffusion
description: >
  The paper's system on the Cuboid (the object it was trained on): approach and contact, then policy_insert alone
  for the whole insertion (trees/diffusion-insertion.yaml, the released script's impedance),
  the feed-forward wrench sampled by the native backend from the shipped DF1 trained on every
  post-contact tick of 1500 Cuboid demonstrations (trees/models/cuboid-df1/train.json says how),
  through the paper's dynamic-system filter at 500 Hz in virtual time. It does not yet insert
  (README, "Where the policy acts"): the shipped expert moves its set-point, which the paper's
  18-value observation cannot follow. `--set policy.backend=constant --set policy.params={}`
  runs the same tree with a zero policy output.
driver:
  plugin: mujoco
object: ../objects/cuboid.yaml
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ../diffusion-insertion.yaml
policy:
  backend: native
  rate_hz: 500
  params:
    model: ../models/cuboid-df1/model.safetensors
filter:
  plugin: ds
success:
  depth_m: 0.02
time_limit_s: 15
seed: 100000                   # evaluation seeds (hole poses) start at 100,000; `collect` uses 0.. (--seed), `optimize` 1000..
trials: 10
