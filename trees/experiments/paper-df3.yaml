name: paper-df3
description: >
  The DF3 row of the paper's evaluation (paper.yaml has the others): the shipped DF3 (N = 512,
  the opt-in layout with the pose and a clock that stops at 4 s with 81 hat features, no internal
  wrench, trained for the soft-yaw impedance of the tasks' tree) in the paper's tree on the Cuboid and the four novel objects, 50 seeded hole poses x 2 trials each,
  at the paper's DF3 rate (141.8 Hz) in virtual time with the DS filter. Its own config so that
  the slower model can run on another machine than the rest of the grid.
seeds:
  evaluation_base: 100000
  poses: 50
trials_per_pose: 2
objects: [cuboid, key, cyl-s, cyl-l, prism]
policies:
  - label: DF3
    paper: DF3
    task: ../tasks/{object}-diffusion.yaml
    model: ../models/cuboid-df3-soft-yaw/model.safetensors
    rates_hz: [141.8]
    filters: [ds]
