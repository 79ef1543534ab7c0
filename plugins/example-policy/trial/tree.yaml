name: approach-then-policy
description: >
  Above the hole, then the task's policy alone: policy_insert holds x, y and the orientation on the
  hole axis (500 N/m, 800 Nm/rad) and leaves the axis itself to the feed-forward push, with 20 N s/m
  of damping so the push does not accelerate the peg unchecked.
root:
  sequence:
    - action:
        primitive: approach
        params:
          height_m: 0.005
          speed_m_s: 0.1
          acceleration_m_s2: 0.5
          stiffness: [1500, 1500, 1500, 100, 100, 100]
          damping_ratio: 2.5
    - action: {primitive: policy_insert, params: {depth_m: 0.025, min_damping: 20}}
