# expect: {dir}/task-model-too-wide.yaml:12:5: model {dir}/models/too-wide.safetensors: invalid model config: hidden = 8192 (must be 1..=4096)
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  depth_m: 0.02
policy:
  backend: native
  params:
    model: models/too-wide.safetensors
