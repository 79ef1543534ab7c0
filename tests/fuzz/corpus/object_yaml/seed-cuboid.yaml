# TacDiffusion's training object: a 35 x 25 x 60 mm cuboid, 0.1 mm clearance.
name: cuboid
description: Cuboid peg 35 x 25 mm, 60 mm long, 0.1 mm diametral clearance
profile:
  kind: box
  size_x_m: 0.035
  size_y_m: 0.025
length_m: 0.060
clearance_m: 0.0001
hole_depth_m: 0.030
success_depth_m: 0.025
friction: 0.3
