name: expert-insertion-slow-slide
description: >
  An experiment's demonstrator, not a shipped baseline: the Cuboid's expert tree
  (expert-insertion.yaml) with the Key tree's shift and a slower slide, so that its
  demonstrations show the corner moving slowly across the surface. The peg is shifted 2.2 mm
  towards -x and 2.5 mm towards -y (offset_m 0) instead of 3.5 mm along the corner diagonal, and a
  translational damping floor of 150 N s/m (about 33 mm/s under the 5 N corner push; 40 in
  expert-insertion.yaml) holds in every phase, with the slide given 2 s. On the Cuboid it
  inserts 99 of seeds 0..99, on the Key 50 of seeds 100000..100099 (the Cuboid's tree: 2 of
  100000..100049; the Key's own tree: 58 of 100 on the evaluation grid). doc/imitation.md,
  "Slow-slide demonstrations", has what a policy trained on them does.
root:
  sequence:
    - subtree: approach-contact.yaml
    - action:
        primitive: corner_insert
        params:
          depth_m: 0.02
          corner_m: [0.0175, 0.0125]
          offset_m: 0.0
          shift_m: [0.0022, 0.0025]
          tilt_rad: 0.16
          push_n: 10
          slide_push_n: 5
          corner_force_n: 5
          slide_stiffness: [0, 0, 0, 100, 100, 0]
          yaw_torque_nm: 0.05
          yaw_frequency_hz: 1.0
          engage_depth_m: 0.002
          engaged_yaw_stiffness: 1.0
          min_damping: 150
          slide_time_s: 2.0
