# expect: {dir}/tree-params-list.yaml:5:13: root.action.params: invalid type: sequence, expected a YAML mapping
root:
  action:
    primitive: contact
    params: [1, 2]
