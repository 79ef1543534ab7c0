# expect: {dir}/task-yaml-syntax.yaml:4:8: mapping values are not allowed in this context
driver:
  plugin: point_mass
   hole: [1
