# expect: {dir}/tree-retry-zero.yaml:4:5: `retry.attempts` must be at least 1
root:
  retry:
    attempts: 0
    child:
      action: {primitive: contact}
