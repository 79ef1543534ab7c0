# expect: {dir}/tree-stiffness-length.yaml:6:7: parameter `stiffness` of primitive `push_insert`: expected 6 numbers, got 5
root:
  action:
    primitive: push_insert
    params:
      stiffness: [500, 500, 0, 800, 800]
