name: expert-insertion-tuned
description: >
  The expert tree of expert-insertion.yaml with the corner_insert parameters found by
  `tacdiff optimize trees/tasks/cuboid-expert.yaml --generations 9 --population 10 --seeds 8
  --jobs 2` (CMA-ES over 12 parameters, seeds 1000-1007, 273 s wall): cost 0.3932 -> 0.2344 on
  those seeds. On the evaluation seeds 0-99 (cuboid-expert-tuned.yaml): 96/100, mean 3.63 s,
  cost 0.312, against the hand-tuned tree's 100/100, mean 6.08 s, cost 0.405. Shorter stages
  (0.3 s slide and stand-up, at the search range's lower bound), a larger shift (5.9 mm) and a
  smaller tilt (0.126 rad). Faster but less reliable; tuned on the cuboid only.
root:
  sequence:
    - subtree: approach-contact.yaml
    - action:
        primitive: corner_insert
        params:
          depth_m: 0.02
          corner_m: [0.0175, 0.0125]
          offset_m: 0.0059
          tilt_rad: 0.1259
          push_n: 6.778
          slide_push_n: 6.267
          corner_force_n: 7.7724
          slide_stiffness: [0, 0, 0, 100, 100, 0]
          yaw_torque_nm: 0.0626
          yaw_frequency_hz: 1.0943
          engage_depth_m: 0.002
          engaged_yaw_stiffness: 1.0
          drop_time_s: 0.2824
          insert_corner_force_n: 1.1972
          slide_time_s: 0.3
          stand_time_s: 0.3
          tilt_time_s: 0.2994
