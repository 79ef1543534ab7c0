name: smoke
description: >
  The paper's grid in miniature, runnable on a fresh clone: the expert on the five objects, the
  expert as a policy backend (through the policy path, the filter and the virtual-time rate) on
  the Cuboid with and without the filter at two inference rates, and the shipped DF1 (the pose
  and clock layout) in the paper's tree on the Cuboid. Two poses per cell, two trials per pose. CI runs it (tests/experiment.rs).
seeds:
  # Evaluation seeds start at 100000: demonstrations (tacdiff collect, seeds 0..) and
  # optimisation (tacdiff optimize, seeds 1000..) use the seeds below, so no evaluated pose was
  # seen in training or tuning.
  evaluation_base: 100000
  poses: 2
trials_per_pose: 2
objects: [cuboid, key, cyl-s, cyl-l, prism]
policies:
  - label: expert
    paper: expert
    task: ../tasks/{object}-expert.yaml
  # The expert skill as a policy backend in the diffusion tree's place (the expert's alignment,
  # then policy_insert), so the policy path, the filter and the virtual-time rate are exercised
  # without a trained model. Deterministic: each pose runs once and counts for both trials.
  - label: expert-backend
    tasks:
      cuboid: ../tasks/cuboid-policy-expert.yaml
    set: ["tree=../diffusion-aligned-insertion.yaml"]
    rates_hz: [1000, 100]
    filters: [ds, hold]
  # The shipped DF1 in the paper's tree (trees/models/cuboid-df1-soft-yaw).
  - label: DF1
    paper: DF1
    tasks:
      cuboid: ../tasks/cuboid-diffusion.yaml
    model: ../models/cuboid-df1-soft-yaw/model.safetensors
    rates_hz: [503.8]
    filters: [ds]
