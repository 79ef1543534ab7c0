# expect: {dir}/broken.rhai:1:1: invalid type: string (a value of 64 characters, not shown), expected struct TreeFile
root:
  sequence:
    - subtree: broken.rhai
