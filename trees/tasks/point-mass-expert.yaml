name: point-mass-expert
description: >
  The expert tree on the point-mass driver (no physics engine): a 10 mm square hole shifted by up
  to 1 mm per seed. For trying trees in milliseconds; it does not jam like the MuJoCo arm.
driver:
  plugin: point_mass
  params:
    hole_width_m: 0.004
    hole_depth_m: 0.03
    perturbation_m: 0.001
    start_height_m: 0.05
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ../expert-insertion.yaml
success:
  depth_m: 0.02
time_limit_s: 10
trials: 5
