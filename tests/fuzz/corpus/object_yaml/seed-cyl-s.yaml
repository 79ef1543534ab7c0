# TacDiffusion's "Cyl-S": cylinder d 20 mm, 50 mm long, 0.02 mm clearance.
name: cyl-s
description: Cylinder d 20 mm, 50 mm long, 0.02 mm diametral clearance
profile:
  kind: cylinder
  diameter_m: 0.020
  ring_segments: 48
length_m: 0.050
clearance_m: 0.00002
hole_depth_m: 0.030
success_depth_m: 0.025
friction: 0.3
