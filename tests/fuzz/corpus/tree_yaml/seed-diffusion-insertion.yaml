name: diffusion-insertion
description: >
  The paper's system: the same approach and contact, then the diffusion policy supplies the
  feed-forward wrench through the filter until the peg is in.
root:
  sequence:
    - subtree: approach-contact.yaml
    - action: {primitive: policy_insert, params: {depth_m: 0.02}}
