name: cyl-l-expert-paper-tuned
description: The paper's expert tuned on the Cuboid (trees/expert-paper-tuned.yaml) on the Cyl-L, under the new physics of doc/simulation.md (chamfers, joint friction, a grasp that can slip), simulated Panda (MuJoCo), hole perturbed per seed (+-2 mm, +-2 deg). `--set tree=../expert-paper.yaml` runs the released parameters under the same physics.
driver:
  plugin: mujoco
  params:
    peg_chamfer_m: 0.0002         # edge breaks, 0.2 mm x 45 deg (doc/simulation.md)
    hole_chamfer_m: 0.0002
    joint_coulomb_friction: 1     # the Panda's identified Coulomb friction (Gaz et al. 2019)
    grasp_force_n: 70             # the Franka Hand's continuous grasp force; the peg can turn in the fingers
object: ../objects/cyl-l.yaml
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ../expert-paper-tuned.yaml
success:
  depth_m: 0.02
time_limit_s: 15               # the released time_max is 10-15 s
seed: 100000                   # evaluation seeds (hole poses) start at 100,000
trials: 10
