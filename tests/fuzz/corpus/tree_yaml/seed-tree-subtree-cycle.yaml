# expect: {dir}/tree-subtree-cycle.yaml:4:7: subtree {dir}/tree-subtree-cycle.yaml includes itself
root:
  sequence:
    - subtree: tree-subtree-cycle.yaml
