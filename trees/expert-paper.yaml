name: expert-paper
description: >
  The paper's expert (MIOS "FFInsertion", released parameters; ../shared/reference/
  tacdiffusion-facts.md, "The expert skill") in mode 0, no state detection: approach p0 and
  contact p1 (the shared subtree: 0.1 m/s, 0.5 m/s^2, K [1500 x3, 100 x3]; 0.03 m/s, 3 N,
  K [500 x3, 100 x3]), then the wiggle p2 (search_a [5, 5, 10, 0, 0, 0] as N and Nm in the TCP
  frame, search_f [1.2, 1.2, 0, 1.2, 1.2, 0] Hz, f_push 10 N) until the peg is 5 mm in, then
  push-insert p3 (f_push 10 N, K [500, 500, 0, 800, 800, 800]). Where the mapping is not exact
  (doc/simulation.md): search_phi and the p2 stiffness are not in the reference notes, so the
  phases are the wiggle's default quadrature (x-y and rx-ry 90 degrees apart) and p2 uses p3's
  K_x; with search_f_z = 0 the z amplitude contributes 10 sin(phi_z) = 0 N; the switch from p2 to
  p3 at 5 mm depth stands in for the script's own end condition.
root:
  sequence:
    - subtree: approach-contact.yaml
    - action:
        primitive: wiggle
        params:
          amplitude: [5.0, 5.0, 10.0, 0.0, 0.0, 0.0]
          frequency_hz: [1.2, 1.2, 0.0, 1.2, 1.2, 0.0]
          phase_rad: [0.0, 1.5707963267948966, 0.0, 0.0, 1.5707963267948966, 0.0]
          push_n: 10
          depth_m: 0.005
          stiffness: [500, 500, 0, 800, 800, 800]
          damping_ratio: 1.0
    - action:
        primitive: push_insert
        params:
          force_n: 10
          depth_m: 0.02
          stiffness: [500, 500, 0, 800, 800, 800]
          damping_ratio: 1.0
