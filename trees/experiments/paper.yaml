name: paper
description: >
  The paper's evaluation (TacDiffusion, success table) on the shipped models (trees/models): the
  expert and the diffusion policies on the Cuboid and the four novel objects, 50 seeded hole
  poses x 2 trials each, every diffusion model at the paper's inference rate in virtual time with
  the DS filter, and the filter ablation (the same trials with `hold`, no filter). DF1 runs the
  paper's tree (approach, contact, policy_insert alone); DF2..DF4 for that tree are not trained
  yet. DF1..DF3-aligned run after the expert's alignment (trees/diffusion-aligned-insertion.yaml),
  an extra comparison that is not the paper's system, so they carry no paper row. `zero` is the
  paper's tree with a zero policy output: what the tree does without the policy.
seeds:
  # Evaluation seeds start at 100000: demonstrations (tacdiff collect, seeds 0..) and
  # optimisation (tacdiff optimize, seeds 1000..) use the seeds below, so no evaluated pose was
  # seen in training or tuning.
  evaluation_base: 100000
  poses: 50
trials_per_pose: 2
objects: [cuboid, key, cyl-s, cyl-l, prism]
policies:
  # Deterministic: each pose runs once and counts for both of its trials.
  - label: expert
    paper: expert
    task: ../tasks/{object}-expert.yaml
  # The paper's rates (RTX 3090): DF1 503.8, DF2 297.5, DF3 141.8, DF4 51.2 Hz. Native backend,
  # exact f32 weights; add `variants: [f16]` (within 1e-3 of the reference on DF3) to compare.
  - label: DF1
    paper: DF1
    task: ../tasks/{object}-diffusion.yaml
    model: ../models/cuboid-df1/model.safetensors
    rates_hz: [503.8]
    filters: [ds, hold]
  - label: zero
    task: ../tasks/{object}-diffusion.yaml
    set: ["policy.backend=constant", "policy.params={}"]
  - label: DF1-aligned
    task: ../tasks/{object}-diffusion-aligned.yaml
    model: ../models/cuboid-df1-aligned/model.safetensors
    rates_hz: [503.8]
    filters: [ds, hold]
  - label: DF2-aligned
    task: ../tasks/{object}-diffusion-aligned.yaml
    model: ../models/cuboid-df2-aligned/model.safetensors
    rates_hz: [297.5]
    filters: [ds, hold]
  - label: DF3-aligned
    task: ../tasks/{object}-diffusion-aligned.yaml
    model: ../models/cuboid-df3-aligned/model.safetensors
    rates_hz: [141.8]
    filters: [ds, hold]
