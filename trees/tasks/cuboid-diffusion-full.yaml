name: cuboid-diffusion-full
description: >
  The paper's tree as it stands (approach, contact, then policy_insert for the whole insertion),
  with DF1 trained on every insertion tick of the expert,
  `tacdiff train --data out/cuboid-demos --neurons 128 --out out/models/cuboid-df1 --budget 1200
  --max-samples 1000000`. It fails here (0/10): the shipped expert aligns the peg by moving its
  set-point (tilt, shift), which a policy that only outputs a feed-forward wrench cannot
  reproduce; see cuboid-diffusion.yaml for the policy in place of the expert's force-domain part.
driver:
  plugin: mujoco
object: ../objects/cuboid.yaml
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ../diffusion-insertion.yaml
policy:
  backend: native
  rate_hz: 500
  params:
    model: ../../out/models/cuboid-df1/model.safetensors
filter:
  plugin: ds
success:
  depth_m: 0.02
time_limit_s: 15
trials: 10
