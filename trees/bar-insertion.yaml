name: bar-insertion
description: >
  The shipped expert (expert-insertion.yaml) for a part other than the Cuboid, here the 40 x 15 mm
  bar (objects/bar.yaml): every parameter as shipped except the tilt direction. corner_m is the
  part's half-sizes swapped, [size_y / 2, size_x / 2], so that the peg tilts down towards its long
  faces (about an axis near its long side); doc/expert.md has the measurements behind the rule
  (the shipped [0.0175, 0.0125], and the half-sizes unswapped, fail on about half the bar's seeds).
root:
  sequence:
    - subtree: approach-contact.yaml
    - action:
        primitive: corner_insert
        params:
          depth_m: 0.02
          corner_m: [0.0075, 0.020]
          offset_m: 0.0035
          tilt_rad: 0.16
          push_n: 10
          slide_push_n: 5
          corner_force_n: 5
          slide_stiffness: [0, 0, 0, 100, 100, 0]
          yaw_torque_nm: 0.05
          yaw_frequency_hz: 1.0
          engage_depth_m: 0.002
          engaged_yaw_stiffness: 1.0
