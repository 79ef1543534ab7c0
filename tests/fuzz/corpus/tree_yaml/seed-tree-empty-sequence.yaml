# expect: {dir}/tree-empty-sequence.yaml:2:1: `sequence` needs at least one child
root:
  sequence: []
