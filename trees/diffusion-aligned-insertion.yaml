name: diffusion-aligned-insertion
description: >
  The diffusion policy in place of the expert's force-domain insertion only: approach and contact
  (the shared subtree), the expert's corner-first alignment (corner_insert with align_only: tilt,
  drop, slide into the hole's corner, stand up), then policy_insert with the impedance the expert
  pushes with (laterally compliant, the expert's engaged yaw spring of 1 Nm/rad that keeps a
  round peg from spinning out of the yaw tolerance, damping floors 40 N s/m and 0.2 Nm s/rad). The
  alignment moves the set-point, which a feed-forward-wrench policy cannot do; the wiggle and push
  that follow are pure feed-forward, which it can. Train on those phases only:
  `tacdiff train --data out/cuboid-demos-v3 --phases wiggle,push ...` (trees/models/README.md).
root:
  sequence:
    - subtree: approach-contact.yaml
    - action:
        primitive: corner_insert
        params:
          align_only: true
          depth_m: 0.02
          corner_m: [0.0175, 0.0125]
          offset_m: 0.0035
          tilt_rad: 0.16
          push_n: 10
          slide_push_n: 5
          corner_force_n: 5
          slide_stiffness: [0, 0, 0, 100, 100, 0]
    - action:
        primitive: policy_insert
        params:
          depth_m: 0.02
          stiffness: [0, 0, 0, 100, 100, 1]
          damping_ratio: 2.5
          min_damping: 40
          min_rot_damping: 0.2
