name: approach-contact
description: >
  Shared by every insertion tree: move above the hole (reference phase p0), then down along the
  hole axis until the peg touches (phase p1).
root:
  sequence:
    - action:
        primitive: approach
        params:
          height_m: 0.01
          speed_m_s: 0.1
          acceleration_m_s2: 0.5
          stiffness: [1500, 1500, 1500, 100, 100, 100]
    - action:
        primitive: contact
        params:
          speed_m_s: 0.03
          force_threshold_n: 3.0
          max_travel_m: 0.03
