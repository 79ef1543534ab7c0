# a valid tree the bad tasks point at
root:
  sequence:
    - action: {primitive: contact}
