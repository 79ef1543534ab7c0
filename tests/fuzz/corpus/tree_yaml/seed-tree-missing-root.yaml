# expect: {dir}/tree-missing-root.yaml:3:6: root: invalid type: unit value, expected enum TreeNode
name: nothing
root:
