# expect: {dir}/tree-bad-fallback-child.yaml:4:7: root.fallback[0]: invalid type: integer `42`, expected enum TreeNode
root:
  fallback:
    - 42
