name: cyl-s-expert-paper
description: The paper's expert (MIOS insertion, released parameters, mode 0) on the cyl-s, simulated Panda (MuJoCo), hole perturbed per seed (+-2 mm, +-2 deg).
driver:
  plugin: mujoco
object: ../objects/cyl-s.yaml
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ../expert-paper.yaml
success:
  depth_m: 0.02
time_limit_s: 15               # the released time_max is 10-15 s
seed: 100000                   # evaluation seeds (hole poses) start at 100,000
trials: 10
