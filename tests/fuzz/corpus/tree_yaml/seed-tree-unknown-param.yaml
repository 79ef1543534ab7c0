# expect: {dir}/tree-unknown-param.yaml:7:11: unknown parameter `force_limit` for primitive `contact`; expected one of: speed_m_s, force_threshold_n, max_travel_m, stiffness, damping_ratio
root:
  sequence:
    - action:
        primitive: contact
        params:
          force_limit: 3.0
