# A sixth part, not one of the paper's five: a flat bar 40 x 15 mm, 60 mm long, 0.1 mm diametral
# clearance (aspect ratio 2.7, against the Cuboid's 1.4). doc/expert.md measures the expert on it.
name: bar
description: Flat bar 40 x 15 mm, 60 mm long, 0.1 mm diametral clearance
profile:
  kind: box
  size_x_m: 0.040
  size_y_m: 0.015
length_m: 0.060
clearance_m: 0.0001
hole_depth_m: 0.030
success_depth_m: 0.025
friction: 0.3
