name: approach-press
description: Move above the hole with the built-in `approach`, then the external `press`.
root:
  sequence:
    - action:
        primitive: approach
        params:
          height_m: 0.01
          speed_m_s: 0.1
          stiffness: [1500, 1500, 1500, 100, 100, 100]
          damping_ratio: 2.5
    - action:
        primitive: press
        params:
          speed_m_s: 0.02
          force_threshold_n: 5.0
          timeout_s: 3.0
          stiffness_n_m: 800
          damping_ratio: 1.4
