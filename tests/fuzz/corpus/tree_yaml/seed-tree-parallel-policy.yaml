# expect: {dir}/tree-parallel-policy.yaml:4:13: root.parallel.policy: unknown variant `some`, expected `all` or `any`
root:
  parallel:
    policy: some
    children:
      - action: {primitive: contact}
