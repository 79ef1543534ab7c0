name: approach-contact
description: >
  Shared by every insertion tree: move above the hole (reference phase p0), then down along the
  hole axis until the peg touches (phase p1). The damping ratio is given per unit mass (D = 2 zeta
  sqrt(K)); the arm's effective mass at the TCP is several kg, so 2.5 here is about 0.7 of critical,
  and the approach waits for the arm to settle on the axis: a residual lateral swing otherwise
  lands the peg 1-2 mm off the hole axis.
root:
  sequence:
    - action:
        primitive: approach
        params:
          height_m: 0.01
          speed_m_s: 0.1
          acceleration_m_s2: 0.5
          stiffness: [1500, 1500, 1500, 100, 100, 100]
          damping_ratio: 2.5
          tolerance_m: 0.0002
          settle_speed_m_s: 0.002
    - action:
        primitive: contact
        params:
          speed_m_s: 0.03
          force_threshold_n: 3.0
          max_travel_m: 0.03
          stiffness: [500, 500, 500, 100, 100, 100]
          damping_ratio: 2.5
          centre: true
