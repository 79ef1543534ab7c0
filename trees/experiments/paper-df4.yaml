name: paper-df4
description: >
  The DF4 row of the paper's evaluation (paper.yaml has the others): the shipped DF4 (N = 1024,
  the opt-in layout with the pose and a clock that stops at 4 s, no internal wrench, trained on
  the same 1500 Cuboid demonstrations as DF1..DF3 but for the released impedance, so it runs in
  the paper's tree with the released K_x, trees/diffusion-insertion.yaml; not retrained for the
  soft-yaw tree of the tasks) on the Cuboid and the four
  novel objects, 50 seeded hole poses x 2 trials each, at the paper's DF4 rate (51.2 Hz) in
  virtual time with the DS filter. Its weights are stored in f16 (trees/models/README.md), and the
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
    model: ../models/cuboid-df4-pose/model.safetensors
    rates_hz: [51.2]
    filters: [ds]
    variants: [f16]
    set: ["tree=../diffusion-insertion.yaml"]
