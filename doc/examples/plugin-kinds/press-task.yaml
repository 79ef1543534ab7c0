name: press-external
description: >
  The external example driver (a rigid body over a table with a 10 mm square hole) and the
  external `press` primitive: approach above the hole, then press down the hole axis until the
  hole's floor pushes back. Build both libraries first:
  cargo build --release -p tacdiff-example-driver -p tacdiff-example-primitive
plugins:
  - ../../../target/release/libtacdiff_example_driver.so
  - ../../../target/release/libtacdiff_example_primitive.so
driver:
  plugin: table_body
  params:
    mass_kg: 2.0
    hole_width_m: 0.01
    hole_depth_m: 0.03
    start_height_m: 0.05
hole:
  position_m: [0.5, 0.0, 0.1]
tree: press-tree.yaml
success:
  depth_m: 0.02
time_limit_s: 5
trials: 1
