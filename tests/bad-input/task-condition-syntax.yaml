# expect: {dir}/task-condition-syntax.yaml:9:23: condition `depth() >`: Script is incomplete
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  depth_m: 0.02
  condition: "depth() >"
