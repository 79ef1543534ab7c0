# expect: {dir}/task-set-expression-unknown-var.yaml:12:5: parameter `alpha`: expression: Variable not found: gain
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  depth_m: 0.02
filter:
  plugin: ds
  params:
    alpha: "= 2 * gain"
