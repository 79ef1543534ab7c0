name: bar-expert
description: The expert insertion skill on the bar, simulated Panda (MuJoCo), hole perturbed per seed.
driver:
  plugin: mujoco
object: ../objects/bar.yaml
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ../bar-insertion.yaml
success:
  depth_m: 0.02
time_limit_s: 15
seed: 100000                   # evaluation seeds (hole poses) start at 100,000; `collect` uses 0.. (--seed), `optimize` 1000..
trials: 10
