# TacDiffusion's "Prism": octagonal prism, side 11 mm, 50 mm long, 0.05 mm clearance.
name: prism
description: Regular octagonal prism, side 11 mm (26.6 mm across flats), 50 mm long, 0.05 mm diametral clearance
profile:
  kind: prism
  sides: 8
  side_m: 0.011
length_m: 0.050
clearance_m: 0.00005
hole_depth_m: 0.030
success_depth_m: 0.025
friction: 0.3
