# expect: {dir}/task-tree-not-found.yaml:6:1: tree file {dir}/no-such-tree.yaml not found
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0, 0.1]
tree: no-such-tree.yaml
success:
  depth_m: 0.02
