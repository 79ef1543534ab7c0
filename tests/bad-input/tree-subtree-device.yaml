# expect: {dir}/tree-subtree-device.yaml:4:7: cannot read tree file /dev/zero: is a character device, not a regular file
root:
  sequence:
    - subtree: /dev/zero
