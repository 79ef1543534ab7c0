name: expert-policy-insertion
description: >
  The paper's tree shape for the `expert` policy backend: approach and contact, then
  policy_insert with its default impedance, the reference's push-insert K_x [500, 500, 0, 800,
  800, 800] N/m, Nm/rad, under which the backend's wiggle + push law was tuned. (The diffusion
  tasks use trees/diffusion-insertion.yaml, with the released script's imitation-phase K_x.)
root:
  sequence:
    - subtree: approach-contact.yaml
    - action: {primitive: policy_insert, params: {depth_m: 0.02}}
