# expect: {dir}/tree-condition-index-range.yaml:4:18: condition `f_ext(9) < -5.0`: f_ext(9): index 9 out of range 0..5
root:
  fallback:
    - condition: "f_ext(9) < -5.0"
    - action: {primitive: contact}
