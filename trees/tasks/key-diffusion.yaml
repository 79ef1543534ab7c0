name: key-diffusion
description: >
  The paper's system on the Key (zero-shot: trained on the Cuboid only): approach and contact, then policy_insert alone
  for the whole insertion (trees/diffusion-insertion.yaml, the released script's impedance),
  the feed-forward wrench sampled by the native backend from the shipped DF2 (N = 256) trained on
  every post-contact tick of 1500 Cuboid demonstrations (trees/models/cuboid-df2-pose/train.json
  says how), at the paper's DF2 rate (297.5 Hz) in virtual time, through the paper's
  dynamic-system filter. Its inputs are an opt-in layout, not the paper's 18 values: the TCP pose
  in the nominal hole frame and the policy's clock (stopping at 4 s) beside the external wrench
  and the twist, without the internal wrench (model.json; doc/imitation.md says why). The paper's
  18-value DF1 trained on the same data runs with `--set
  policy.params.model=../models/cuboid-df1/model.safetensors` (it does not insert); `--set
  policy.backend=constant --set policy.params={}` runs the same tree with a zero policy output.
driver:
  plugin: mujoco
object: ../objects/key.yaml
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ../diffusion-insertion.yaml
policy:
  backend: native
  rate_hz: 297.5
  params:
    model: ../models/cuboid-df2-pose/model.safetensors
filter:
  plugin: ds
success:
  depth_m: 0.02
time_limit_s: 15
seed: 100000                   # evaluation seeds (hole poses) start at 100,000; `collect` uses 0.. (--seed), `optimize` 1000..
trials: 10
