# expect: {dir}/tree-nan-param.yaml:6:7: parameter `force_n` of primitive `push_insert`: must be a finite number, got NaN
root:
  action:
    primitive: push_insert
    params:
      force_n: .nan
