name: paper-df4
description: >
  The DF4 row of the paper's evaluation (paper.yaml has the others): the shipped DF4 (N = 1024,
  the opt-in layout of DF1..DF3 with the pose and a clock that stops at 4 s with 81 hat features,
  no internal wrench, trained on the same 1500 Cuboid demonstrations for the tasks' soft-yaw
  tree, trees/diffusion-insertion-soft-yaw.yaml) on the Cuboid and the four novel objects, 50
  seeded hole poses x 2 trials each, at the paper's DF4 rate (51.2 Hz) and at DF3's (141.8 Hz,
  where it inserts the Cuboid more often and the Key less; doc/imitation.md) in virtual time with
  the DS filter. Its weights are stored in f16 (trees/models/README.md), and the
  native backend runs fc1..fc3 in f16 too (`variants`).
seeds:
  evaluation_base: 100000
  poses: 50
trials_per_pose: 2
objects: [cuboid, key, cyl-s, cyl-l, prism]
policies:
  - label: DF4
    paper: DF4
    task: ../tasks/{object}-diffusion.yaml
    model: ../models/cuboid-df4-soft-yaw/model.safetensors
    rates_hz: [51.2, 141.8]
    filters: [ds]
    variants: [f16]
