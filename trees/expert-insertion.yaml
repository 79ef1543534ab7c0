name: expert-insertion
description: >
  The expert baseline: approach and contact, then push straight in; if the peg does not go in
  within 2 s, search with a wiggle while pushing until it does.
root:
  sequence:
    - subtree: approach-contact.yaml
    - fallback:
        - timeout:
            seconds: 2.0
            child:
              action: {primitive: push_insert, params: {force_n: 10, depth_m: 0.02}}
        - action:
            primitive: wiggle
            params:
              push_n: 8
              depth_m: 0.02
