# expect: {dir}/tree-condition-syntax.yaml:4:29: condition `depth() >> `: Script is incomplete
root:
  fallback:
    - condition: "depth() >> "
    - action: {primitive: contact}
