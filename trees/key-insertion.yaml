name: key-insertion
description: >
  The expert tree of expert-insertion.yaml with parameters for the key's thin blade (3 mm across
  x, 8 mm along y, ridge and step). A 1.6 mm wide slot end cannot be hit by one drop under a
  +-2 mm perturbation, so the peg tilts down along the 45 degree diagonal (its +x, +y corner at
  (0.4, 4) mm is then the lowest point, 0.2-0.3 mm below the next one) and is shifted 2.2 mm
  towards -x and 2.5 mm towards -y: the corner starts on the -x side of the slot or already over
  it, and the lateral push drags it across the surface until it falls in and on into the slot's
  +x, +y corner. The slide is slowed by a lateral damping floor of 300 N s/m (about 10 mm/s: at
  the cuboid's 40 N s/m the corner crosses the 1.6-3 mm slot before it can drop) and stops 2.5 mm
  from the nominal axis (just past the largest perturbation). 100 seeds: see README "Measured".
root:
  sequence:
    - subtree: approach-contact.yaml
    - action:
        primitive: corner_insert
        params:
          depth_m: 0.02
          corner_m: [0.004, 0.004]
          offset_m: 0.0
          shift_m: [0.0022, 0.0025]
          tilt_rad: 0.25
          travel_m: 0.0025
          min_damping: 300
          push_n: 10
          slide_push_n: 5
          corner_force_n: 5
          slide_time_s: 2.0
          slide_stiffness: [0, 0, 0, 100, 100, 0]
          yaw_torque_nm: 0.05
          yaw_frequency_hz: 1.0
          engage_depth_m: 0.002
          engaged_yaw_stiffness: 1.0
