# expect: {dir}/task-unknown-driver.yaml:3:3: unknown driver plugin `ur5e`; 
driver:
  plugin: ur5e
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  depth_m: 0.02
