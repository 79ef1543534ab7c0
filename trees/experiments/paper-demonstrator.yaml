name: paper-demonstrator
description: >
  The paper's baseline as the paper defines it: the expert policy that recorded the
  demonstrations (the Cuboid's expert tree, trees/expert-insertion.yaml), run unchanged on the
  Cuboid and the four novel objects, 50 seeded hole poses x 2 trials each. paper.yaml's `expert`
  row gives the Key its own tree (trees/key-insertion.yaml: a smaller shift and a slower slide
  for the 2.4 mm blade) and is the stronger baseline; on the other four objects both rows run
  the same tree. The expert is deterministic: each pose runs once and counts for both trials.
seeds:
  evaluation_base: 100000
  poses: 50
trials_per_pose: 2
objects: [cuboid, key, cyl-s, cyl-l, prism]
policies:
  - label: expert-demonstrator
    paper: expert
    task: ../tasks/{object}-expert.yaml
    set: ["tree=../expert-insertion.yaml"]
