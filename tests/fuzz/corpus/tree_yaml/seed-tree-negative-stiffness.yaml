# expect: {dir}/tree-negative-stiffness.yaml:6:7: parameter `stiffness` of primitive `push_insert`: element 2: -10 is out of range [0, 100000] [N/m, Nm/rad]
root:
  action:
    primitive: push_insert
    params:
      stiffness: [500, 500, -10, 800, 800, 800]
