name: expert-insertion
description: >
  The expert baseline (the reference skill FFInsertion with state detection, mode 1): approach
  and contact (the shared subtree), then expert_insert: while the force/motion state detector
  says the peg rests or jams on the lip it searches (oscillating feed-forward wrench search_a,
  search_f, search_phi under the search stiffness, plus a lateral push away from the contact's
  centre of pressure), and once the peg slides in it pushes straight in under the insertion
  stiffness. Search parameters: `tacdiff optimize trees/tasks/cuboid-expert.yaml`.
root:
  sequence:
    - subtree: approach-contact.yaml
    - action:
        primitive: expert_insert
        params:
          push_n: 10
          depth_m: 0.02
          # Best of `tacdiff optimize trees/tasks/cuboid-expert.yaml --generations 20
          # --population 12 --seeds 4` (seeds 1000-1003): cost 1.912, 0/4 successes.
          search_amplitude: [0.0, 3.0357, 2.866, 0.0, 0.6793, 0.5629]
          search_frequency_hz: [2.2804, 0.9367, 0.0905, 1.4264, 0.0, 0.4]
          search_phase_rad: [0.0, 0.4017, 0.0, 2.0473, 1.3355, 0.3794]
          search_stiffness: [1475.9122, 1475.9122, 0, 2.0, 2.0, 2.0]
          insert_stiffness: [500, 500, 0, 800, 800, 800]
          centring_force_n: 4
          mode: 1
