name: diffusion-insertion
description: >
  The paper's system: the same approach and contact, then the diffusion policy supplies the
  feed-forward wrench through the filter until the peg is in. The impedance is the released
  experiment script's for its imitation phase, K_x = [500, 500, 800, 100, 100, 100] N/m, Nm/rad,
  around the nominal hole pose at the success depth (so the z spring also pushes, 16 N at the lip).
root:
  sequence:
    - subtree: approach-contact.yaml
    - action:
        primitive: policy_insert
        params:
          depth_m: 0.02
          stiffness: [500, 500, 800, 100, 100, 100]
