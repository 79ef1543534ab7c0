fn tick(p) {
  let s = p.stiffness;
  let o = [0.0, 0.0, -0.001 * p.elapsed];
  #{ offset: o, stiffness: s, damping_ratio: 0.7, status: if depth() > 0.02 { "success" } else { "running" } }
}
