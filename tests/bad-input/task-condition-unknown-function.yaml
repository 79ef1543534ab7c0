# expect: {dir}/task-condition-unknown-function.yaml:9:32: condition `depth() > 0.01 && frobnicate(2) > 1.0`: unknown function `frobnicate` with 1 argument; signals are time(), depth(), lateral(), hole_pos(i), force(), f_ext(i), f_in(i), twist(i)
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  depth_m: 0.02
  condition: "depth() > 0.01 && frobnicate(2) > 1.0"
