// defines start but no tick
fn start(p) { }
