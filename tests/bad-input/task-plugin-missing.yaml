# expect: {dir}/task-plugin-missing.yaml:10:5: cannot load plugin {dir}/libnothere.so: no such file
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  depth_m: 0.02
plugins:
  - libnothere.so
