# expect: {dir}/task-model-missing.yaml:12:5: model file {dir}/models/not-trained-yet.safetensors not found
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
    model: models/not-trained-yet.safetensors
