name: expert-paper-tuned
description: >
  The paper's expert in mode 1 (trees/expert-paper-mode1.yaml: approach, contact, then
  `expert_insert` with state detection), its 18 search parameters tuned by `tacdiff optimize`
  (CMA-ES; the authors used PI-BB weighting) with the authors' budget of 20 updates x 12
  samples, 12 seeded trials per sample (seeds 1000-1011), on the Cuboid under the new physics of
  doc/simulation.md (0.2 mm chamfers, the Panda's joint friction, a grasp that can slip at 70 N).
  The optimiser's line: tacdiff optimize trees/tasks/cuboid-expert-paper.yaml: best of 20 generations x 12 candidates, 12 seeds each from 1000; cost 0.5082, 12/12 successes
root:
  sequence:
    - subtree: approach-contact.yaml
    - action:
        primitive: expert_insert
        params:
          mode: detect
          push_n: 10
          depth_m: 0.02
          search_amplitude: [5.3808, 6.3518, 7.596, 0.053, 0.3479, 0.2121]
          search_frequency_hz: [1.3278, 2.9687, 0, 2.4812, 0.834, 0]
          search_phase_rad: [0, 0, 0, 0.9673, 1.2507, 0]
          search_stiffness: [755.249, 755.249, 0, 149.539, 149.539, 149.539]
          insert_stiffness: [500, 500, 0, 800, 800, 800]
          contact_force_n: 3.0
          centre: false
          stuck_time_s: 0
          centring_force_n: 0
