# expect: {dir}/tree-subtree-missing.yaml:4:7: cannot read tree file {dir}/approach-nowhere.yaml: No such file or directory (os error 2)
root:
  sequence:
    - subtree: approach-nowhere.yaml
