name: zero
root:
  sequence:
    - subtree: /dev/zero
