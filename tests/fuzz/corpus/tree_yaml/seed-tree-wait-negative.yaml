# expect: {dir}/tree-wait-negative.yaml:4:14: `wait.seconds` must be a finite, non-negative number of seconds, got -0.5
root:
  sequence:
    - wait: {seconds: -0.5}
