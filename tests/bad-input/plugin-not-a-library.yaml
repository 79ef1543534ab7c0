# A task whose `plugins:` entry is not a library and whose filter only a library could provide.
# `validate` without --load-plugins must not open it (warning: not checked); with it, the dlopen
# error is reported at plugins[0] (tests/cli.rs).
driver:
  plugin: point_mass
hole:
  position_m: [0.5, 0.0, 0.1]
tree: ok-tree.yaml
success:
  depth_m: 0.02
filter:
  plugin: low_pass
  params: {cutoff_hz: 5.0}
plugins:
  - plugins/not-a-library.so
