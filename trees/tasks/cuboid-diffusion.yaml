name: cuboid-diffusion
description: >
  The diffusion policy on the cuboid (the object it was trained on):
  approach and contact as in the expert tree, then policy_insert with the feed-forward wrench
  sampled by the native backend from the model trained with
  `tacdiff train --data out/cuboid-demos --neurons 128 --out out/models/cuboid-df1`, smoothed by
  the paper's dynamic-system filter. The policy runs at 500 Hz in virtual time (the paper's DF1
  ran at 503.8 Hz on an RTX 3090).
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
    model: out/models/cuboid-df1/model.safetensors   # relative to the working directory
filter:
  plugin: ds
success:
  depth_m: 0.02
time_limit_s: 15
trials: 10
