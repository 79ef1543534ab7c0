# The robot side of a two-computer setup (doc/remote.md): the real Franka, the paper's tree, the
# policy's wrench from a `tacdiff serve` on another computer. Real time only: beside a simulated
# driver the trial ends at once with an error. tests/docs.rs validates this file.
name: cuboid-remote
driver:
  plugin: franka
  params:
    address: 172.16.0.2          # the robot's FCI address
    ee_xyz_m: [0, 0, 0.045]      # the peg tip beyond the hand's TCP
object: ../../trees/objects/cuboid.yaml
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ../../trees/diffusion-insertion.yaml
policy:
  backend: remote
  params:
    send_to: 172.16.0.10:1501    # the inference computer (released port 1501)
    listen_on: 0.0.0.0:2333      # where actions come back (released port 2333; serve's --reply)
    max_age_s: 0.1               # staleness limit [s]
filter:
  plugin: ds
success:
  depth_m: 0.02
time_limit_s: 15
