name: diffusion-insertion-soft-yaw
description: >
  The paper's tree (approach, contact, then the diffusion policy's feed-forward through the
  filter until the peg is in) with the policy's yaw spring softened from the released script's
  100 to 5 Nm/rad: K_x = [500, 500, 800, 100, 100, 5] N/m, Nm/rad around the nominal hole pose at
  the success depth. The expert stands the peg up with zero yaw stiffness, so the hole's walls
  turn it into a hole turned by up to 2 degrees; under the released 100 Nm/rad the policy has to
  cancel that spring itself (a_eq's yaw torque), falls short by a fraction, and the peg stays
  on the lip of every hole turned +0.02 rad or more. The shipped models of `<object>-diffusion.yaml`
  learned a_eq recorded for this impedance (`collect --equivalent-for` this file; doc/imitation.md).
root:
  sequence:
    - subtree: approach-contact.yaml
    - action:
        primitive: policy_insert
        params:
          depth_m: 0.02
          stiffness: [500, 500, 800, 100, 100, 5]
