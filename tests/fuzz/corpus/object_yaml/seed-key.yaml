# TacDiffusion's "Key": a 37 mm long flat blade. The paper gives no profile; this one is ours:
# a 2.4 mm thick, 8 mm wide blade with a step on one face and a ridge on the other (asymmetric,
# so it enters one way only), 0.05 mm diametral clearance.
name: key
description: Key-like flat blade 8 x 2.4 mm (stepped, ridged), 37 mm long, 0.05 mm clearance
profile:
  kind: key
  rects:
    - [-0.0012, -0.0040, 0.0004, 0.0040]   # blade core
    - [0.0004, -0.0040, 0.0012, 0.0005]    # step: full thickness on one half only
    - [-0.0018, 0.0010, -0.0012, 0.0030]   # ridge on the other face
length_m: 0.037
clearance_m: 0.00005
hole_depth_m: 0.020
success_depth_m: 0.016
friction: 0.3
