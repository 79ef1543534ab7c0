# expect: {dir}/broken.rhai:1:1: invalid type: (a value of
root:
  sequence:
    - subtree: broken.rhai
