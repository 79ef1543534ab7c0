# expect: {dir}/tree-unknown-node.yaml:3:3: root: unknown variant `sequense`, expected one of `sequence`, `fallback`, `select`, `reactive_sequence`, `reactive_fallback`, `reactive_select`, `parallel`, `timeout`, `retry`, `invert`, `always_succeed`, `wait`, `condition`, `action`, `script`, `subtree`
root:
  sequense:
    - action: {primitive: contact}
