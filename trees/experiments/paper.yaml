name: paper
description: >
  The paper's evaluation (TacDiffusion, success table) on the shipped models (trees/models): the
  expert and the diffusion policies on the Cuboid and the four novel objects, 50 seeded hole
  poses x 2 trials each, every diffusion model at the paper's inference rate in virtual time with
  the DS filter, and the filter ablation (the same trials with `hold`, no filter) for DF2. Every
  diffusion row runs the paper's tree (approach, contact, policy_insert alone), the tasks' with
  the yaw spring softened to 5 Nm/rad (trees/diffusion-insertion-soft-yaw.yaml). DF1..DF3 are
  the opt-in layout that inserts (model.json: the TCP pose in the nominal hole frame and a clock
  that stops at 4 s, with 81 hat features of it, as inputs, no internal wrench; doc/imitation.md
  says why); `DF1-paper-inputs` is the paper's 18-value observation, trained on the same
  demonstrations for the released impedance and run with it. `zero` is the tasks' tree with a
  zero policy output: what the tree does without the policy. DF3 is in its own config
  (paper-df3.yaml) so that this grid and that one can run on separate machines. The `expert`
  row runs each object's expert task, which gives the Key its own tree; the paper's baseline,
  the demonstrated expert run unchanged on every object, is paper-demonstrator.yaml.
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
  # exact f32 weights; add `variants: [f16]` to compare reduced precision.
  - label: DF1
    paper: DF1
    task: ../tasks/{object}-diffusion.yaml
    model: ../models/cuboid-df1-soft-yaw/model.safetensors
    rates_hz: [503.8]
    filters: [ds]
  - label: DF2
    paper: DF2
    task: ../tasks/{object}-diffusion.yaml
    model: ../models/cuboid-df2-soft-yaw/model.safetensors
    rates_hz: [297.5]
    filters: [ds, hold]
  - label: DF1-paper-inputs
    task: ../tasks/{object}-diffusion.yaml
    model: ../models/cuboid-df1/model.safetensors
    rates_hz: [503.8]
    filters: [ds]
    set: ["tree=../diffusion-insertion.yaml"]
  - label: zero
    task: ../tasks/{object}-diffusion.yaml
    set: ["policy.backend=constant", "policy.params={}"]
