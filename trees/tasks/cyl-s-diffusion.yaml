name: cyl-s-diffusion
description: >
  The paper's system on the Cyl-S (zero-shot: trained on the Cuboid only): approach and contact, then policy_insert alone
  for the whole insertion (trees/diffusion-insertion-soft-yaw.yaml: the released script's
  impedance with the yaw spring softened to 5 Nm/rad), the feed-forward wrench sampled by the
  native backend from the shipped DF2 (N = 256) trained on every post-contact tick of 1500 Cuboid
  demonstrations (trees/models/cuboid-df2-soft-yaw/train.json says how), at the paper's DF2 rate
  (297.5 Hz) in virtual time, through the paper's dynamic-system filter. Its inputs are an
  opt-in layout, not the paper's 18 values: the TCP pose in the nominal hole frame and the
  policy's clock (stopping at 4 s, with 81 hat features of it) beside the external wrench and the
  twist, without the internal wrench (model.json; doc/imitation.md says why). DF3 runs with `--set
  policy.params.model=../models/cuboid-df3-soft-yaw/model.safetensors --set policy.rate_hz=141.8`,
  DF4 (f16) with `--set policy.params.model=../models/cuboid-df4-soft-yaw/model.safetensors --set
  policy.rate_hz=51.2 --set policy.params.precision=f16`;
  the models trained for the released impedance with `--set tree=../diffusion-insertion.yaml
  --set policy.params.model=../models/cuboid-df2-pose/model.safetensors` (or -df1-pose,
  -df3-pose; the paper's 18-value DF1: cuboid-df1, which does not insert); `--set
  policy.backend=constant --set policy.params={}` runs the same tree with a zero policy output.
driver:
  plugin: mujoco
object: ../objects/cyl-s.yaml
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ../diffusion-insertion-soft-yaw.yaml
policy:
  backend: native
  rate_hz: 297.5
  params:
    model: ../models/cuboid-df2-soft-yaw/model.safetensors
filter:
  plugin: ds
success:
  depth_m: 0.02
time_limit_s: 15
seed: 100000                   # evaluation seeds (hole poses) start at 100,000; `collect` uses 0.. (--seed), `optimize` 1000..
trials: 10
