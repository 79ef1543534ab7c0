# expect: {dir}/tree-two-keys.yaml:4:7: root.sequence[0]: invalid value: map, expected map with a single key
root:
  sequence:
    - action: {primitive: contact}
      wait: {seconds: 1}
