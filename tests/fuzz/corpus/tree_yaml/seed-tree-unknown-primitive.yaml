# expect: {dir}/tree-unknown-primitive.yaml:5:9: unknown primitive `teleport`; 
root:
  sequence:
    - action:
        primitive: teleport
