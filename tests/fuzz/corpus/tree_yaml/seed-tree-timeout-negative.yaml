# expect: {dir}/tree-timeout-negative.yaml:4:5: `timeout.seconds` must be a finite, non-negative number of seconds, got -3
root:
  timeout:
    seconds: -3
    child:
      action: {primitive: contact}
