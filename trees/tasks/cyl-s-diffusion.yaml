name: cyl-s-diffusion
description: >
  The diffusion policy on the cyl-s (zero-shot: trained on the Cuboid only): approach and contact, the expert's corner-first
  alignment (corner_insert with align_only), then policy_insert with the feed-forward wrench
  sampled by the native backend from DF1 trained on the expert's wiggle and push phases,
  `tacdiff train --data out/cuboid-demos-v2 --phases wiggle,push --neurons 128 --out
  out/models/cuboid-df1-aligned --budget 600 --max-samples 1000000`, smoothed by the paper's
  dynamic-system filter. The policy runs at 500 Hz in virtual time (the paper's DF1 ran at
  503.8 Hz on an RTX 3090). The model is not in the repository: train it first.
driver:
  plugin: mujoco
object: ../objects/cyl-s.yaml
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ../diffusion-aligned-insertion.yaml
policy:
  backend: native
  rate_hz: 500
  params:
    model: ../../out/models/cuboid-df1-aligned/model.safetensors
filter:
  plugin: ds
success:
  depth_m: 0.02
time_limit_s: 15
trials: 10
