# expect: {dir}/task-unknown-field.yaml:9:1: unknown field `trails`, expected one of `name`, `description`, `driver`, `object`, `hole`, `tree`, `policy`, `filter`, `success`, `time_limit_s`, `seed`, `trials`, `record`, `vars`, `plugins`
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  depth_m: 0.02
trails: 5
