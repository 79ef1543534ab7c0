name: prism-diffusion-aligned
description: >
  An extra task beside the paper's tree (not the paper's system): the diffusion policy on the
  Prism (zero-shot: trained on the Cuboid only) after the expert's own alignment. Approach and contact, the expert's
  corner-first alignment (corner_insert with align_only: tilt, drop, slide into the hole's
  corner, stand up), then policy_insert with the feed-forward wrench sampled by the native
  backend from the shipped DF1 trained on the expert's wiggle and push phases only
  (trees/models/cuboid-df1-aligned/train.json says how), smoothed by the paper's
  dynamic-system filter, at 500 Hz in virtual time (the paper's DF1 ran at 503.8 Hz). The
  alignment decides most outcomes here, so policy and expert tend to succeed on the same seeds.
driver:
  plugin: mujoco
object: ../objects/prism.yaml
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ../diffusion-aligned-insertion.yaml
policy:
  backend: native
  rate_hz: 500
  params:
    model: ../models/cuboid-df1-aligned/model.safetensors
filter:
  plugin: ds
success:
  depth_m: 0.02
time_limit_s: 15
seed: 100000                   # evaluation seeds (hole poses) start at 100,000; `collect` uses 0.. (--seed), `optimize` 1000..
trials: 10
