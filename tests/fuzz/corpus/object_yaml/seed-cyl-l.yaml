# TacDiffusion's "Cyl-L": cylinder d 30 mm, 50 mm long, 0.025 mm clearance.
name: cyl-l
description: Cylinder d 30 mm, 50 mm long, 0.025 mm diametral clearance
profile:
  kind: cylinder
  diameter_m: 0.030
  ring_segments: 48
length_m: 0.050
clearance_m: 0.000025
hole_depth_m: 0.030
success_depth_m: 0.025
friction: 0.3
