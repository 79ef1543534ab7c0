fn start(p) { }
fn tick(p) {
    if p.elapsed > 0.5 { #{ status: "success" } } else { #{ wrench: [0.0, 0.0, p.push_n ?? 1.0, 0.0, 0.0, 0.0] } }
}
