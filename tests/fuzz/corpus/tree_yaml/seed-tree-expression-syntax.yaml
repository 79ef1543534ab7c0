# expect: {dir}/tree-expression-syntax.yaml:6:7: parameter `force_n`: expression: Script is incomplete
root:
  action:
    primitive: push_insert
    params:
      force_n: "= 2 *"
