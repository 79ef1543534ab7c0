# expect: {dir}/tree-subtree-missing.yaml:4:7: cannot read tree file {dir}/approach-nowhere.yaml: no such file
root:
  sequence:
    - subtree: approach-nowhere.yaml
