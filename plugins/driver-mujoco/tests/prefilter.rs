//! The cylinder-box pre-filter changes nothing but the cost: traces with it on and off are
//! identical bit for bit (own test binary: the switch is process-global).
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use nalgebra::Translation3;
use tacdiff_driver_mujoco::prefilter;
use tacdiff_driver_mujoco::testkit::Impedance;

fn trace(name: &str, on: bool) -> (Vec<f64>, std::time::Duration) {
    prefilter::set_enabled(on);
    let obj = object(name);
    let mut d = driver_at(name, &in_hole(0.0002, -0.0001, -0.0005));
    let hole = *d.true_hole();
    let mut imp = Impedance::new(hole * Translation3::new(0.0, 0.0, obj.hole_depth_m), Default::default())
        .with_axis_stiffness(0.0);
    let mut out = Vec::new();
    let t0 = std::time::Instant::now();
    run(&mut d, &mut imp, 800, |k, d, s, imp| {
        if k == 0 {
            imp.q_rest = s.q;
            imp.feed_forward_tcp[0] = 3.0;
            imp.feed_forward_tcp[2] = 10.0;
        }
        out.extend_from_slice(s.q.as_slice());
        out.extend_from_slice(s.external_wrench.as_slice());
        out.push(d.contacts().len() as f64);
    });
    (out, t0.elapsed())
}

#[test]
fn prefilter_is_exact() {
    for name in ["cyl-s", "cyl-l"] {
        let (a, ta) = trace(name, false);
        let (b, tb) = trace(name, true);
        prefilter::set_enabled(true);
        let same = a.len() == b.len() && a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits());
        println!("{name}: 800 ticks without the pre-filter {ta:.2?}, with it {tb:.2?}; identical: {same}");
        assert!(same, "{name}: the pre-filter changed the simulation");
    }
}
