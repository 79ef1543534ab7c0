# expect: {dir}/tree-param-type.yaml:6:7: parameter `force_n` of primitive `push_insert`: expected number, got a list
root:
  action:
    primitive: push_insert
    params:
      force_n: [10]
