# expect: {dir}/tree-out-of-range.yaml:6:7: parameter `force_threshold_n` of primitive `contact`: 1000 is out of range [0.1, 100] [N]
root:
  action:
    primitive: contact
    params:
      force_threshold_n: 1000
