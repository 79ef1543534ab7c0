# expect: {dir}/tree-unknown-primitive.yaml:5:9: unknown primitive `teleport`; expected one of: approach, contact, policy_insert, push_insert, wiggle
root:
  sequence:
    - action:
        primitive: teleport
