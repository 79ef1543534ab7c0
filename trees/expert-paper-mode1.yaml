name: expert-paper-mode1
description: >
  The paper's expert (released parameters, as trees/expert-paper.yaml) in mode 1, with state
  detection: after approach and contact, `expert_insert` searches with the wiggle (search_a
  [5, 5, 10, 0, 0, 0], search_f [1.2, 1.2, 0, 1.2, 1.2, 0], f_push 10 N) while the detector says
  the peg rests on the lip (axial force above F_ext_contact = 3 N), and pushes straight in
  (p3's K [500, 500, 0, 800, 800, 800]) once it slides in. The search stiffness is p3's K_x (the
  released p2 K_x is not in the reference notes); no lift-and-re-centre (stuck_time_s 0) and no
  centring force, which the released skill does not have.
root:
  sequence:
    - subtree: approach-contact.yaml
    - action:
        primitive: expert_insert
        params:
          mode: detect
          push_n: 10
          depth_m: 0.02
          search_amplitude: [5.0, 5.0, 10.0, 0.0, 0.0, 0.0]
          search_frequency_hz: [1.2, 1.2, 0.0, 1.2, 1.2, 0.0]
          search_phase_rad: [0.0, 1.5707963267948966, 0.0, 0.0, 1.5707963267948966, 0.0]
          search_stiffness: [500, 500, 0, 800, 800, 800]
          insert_stiffness: [500, 500, 0, 800, 800, 800]
          contact_force_n: 3.0
          centre: false
          stuck_time_s: 0
          centring_force_n: 0
