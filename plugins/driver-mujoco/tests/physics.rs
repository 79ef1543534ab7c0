//! Contact physics of the five objects: insertion, wall penetration, jamming, F/T reading.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use nalgebra::{Translation3, UnitQuaternion, Vector3};
use tacdiff_core::spatial::{Wrench, rotate6};
use tacdiff_driver_mujoco::testkit::{Impedance, feed_forward_base, spring_damper};

/// A peg placed on the hole axis (tip 1 mm inside the entry) inserts to full depth under a
/// constant 10 N push, also when pressed sideways into the walls (4 N, 3 N), and no part of it
/// ever sits more than 0.01 mm inside a wall (checked geometrically from the poses).
#[test]
fn inserts_on_axis_and_never_penetrates_the_walls() {
    let mut report = Vec::new();
    for name in OBJECTS {
        for lateral in [false, true] {
            let obj = object(name);
            let start = in_hole(0.0, 0.0, 0.001);
            let mut d = driver_at(name, &start);
            let hole = *d.true_hole();
            let mut imp =
                Impedance::new(hole * Translation3::new(0.0, 0.0, obj.hole_depth_m), Default::default())
                    .with_axis_stiffness(0.0);
            let mut pen: f64 = 0.0;
            let mut bottom: f64 = 0.0;
            let mut worst_at = (0usize, nalgebra::Isometry3::identity());
            run(&mut d, &mut imp, 1200, |k, d, s, imp| {
                if k == 0 {
                    imp.q_rest = s.q;
                    imp.feed_forward_tcp[2] = 10.0;
                    if lateral {
                        imp.feed_forward_tcp[0] = 4.0;
                        imp.feed_forward_tcp[1] = 3.0;
                    }
                }
                let p = d.wall_penetration();
                if p > pen {
                    pen = p;
                    worst_at = (k, d.peg_in_hole());
                }
                bottom = bottom.max(d.bottom_penetration());
            });
            let depth = d.insertion_depth();
            report.push(format!(
                "{name:<7} lateral={lateral:<5} depth {:.3} mm (hole {:.1} mm), max wall penetration {:.5} mm, bottom {:.4} mm",
                depth * 1e3,
                obj.hole_depth_m * 1e3,
                pen * 1e3,
                bottom * 1e3
            ));
            assert!(depth >= obj.success_depth_m, "{name} lateral={lateral}: stopped at {depth} m");
            assert!(depth <= obj.hole_depth_m + 2e-4, "{name}: went through the bottom ({depth} m)");
            assert!(
                pen < 1e-5,
                "{name} lateral={lateral}: wall penetration {pen} m at tick {} peg {:?}",
                worst_at.0,
                worst_at.1
            );
        }
    }
    for r in &report {
        println!("{r}");
    }
}

/// The cuboid resting on the lip 0.5 mm off the axis, tilted 0.5 deg towards the hole, pushed
/// down at the hole axis, stays stuck: it does not fall in by itself.
#[test]
fn off_axis_tilted_peg_jams_on_the_lip() {
    for name in ["cuboid", "cyl-s"] {
        let tilt = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.5f64.to_radians());
        let start = nalgebra::Isometry3::from_parts(Translation3::new(0.0005, 0.0, -0.0005), tilt);
        let mut d = driver_at(name, &start);
        let hole = *d.true_hole();
        let target = hole * nalgebra::Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.01), tilt);
        let mut imp = Impedance::new(target, Default::default()).with_axis_stiffness(0.0);
        let mut min_x: f64 = 1.0;
        run(&mut d, &mut imp, 1500, |k, d, s, imp| {
            if k == 0 {
                imp.q_rest = s.q;
                imp.feed_forward_tcp[2] = 10.0;
            }
            if k > 200 {
                min_x = min_x.min(d.peg_in_hole().translation.x);
            }
        });
        let p = d.peg_in_hole();
        println!(
            "{name}: after 1.5 s depth {:.4} mm, offset {:.4} mm (min {:.4} mm), tilt {:.3} deg, penetration {:.5} mm",
            p.translation.z * 1e3,
            p.translation.x * 1e3,
            min_x * 1e3,
            p.rotation.angle().to_degrees(),
            d.wall_penetration() * 1e3
        );
        assert!(p.translation.z < 0.5e-3, "{name}: fell in to {} m", p.translation.z);
        let gap = 0.5 * object(name).clearance_m;
        assert!(min_x > 2.0 * gap, "{name}: slid to the axis ({min_x} m)");
    }
}

/// At rest on the hole's bottom, the external wrench equals minus the commanded Cartesian wrench
/// (expressed in the TCP frame, about the TCP) within 2 %.
#[test]
fn external_wrench_matches_the_push_at_rest() {
    for (name, lateral) in [("cuboid", 0.0), ("cuboid", 5.0), ("cyl-s", 0.0)] {
        let obj = object(name);
        let mut d = driver_at(name, &in_hole(0.0, 0.0, 0.001));
        let hole = *d.true_hole();
        let mut imp =
            Impedance::new(hole * Translation3::new(0.0, 0.0, obj.hole_depth_m), Default::default())
                .with_axis_stiffness(0.0);
        let mut cmd_acc = Wrench::zeros();
        let mut read_acc = Wrench::zeros();
        let n = 200;
        run(&mut d, &mut imp, 1500, |k, _d, s, imp| {
            if k == 0 {
                imp.q_rest = s.q;
                imp.feed_forward_tcp[2] = 10.0;
                imp.feed_forward_tcp[0] = lateral;
            }
            if k >= 1500 - n {
                let f = spring_damper(imp, s) + feed_forward_base(imp, s);
                let rt = s.pose.rotation.to_rotation_matrix().into_inner().transpose();
                cmd_acc += rotate6(&rt, &f);
                read_acc += s.external_wrench;
            }
        });
        let cmd = cmd_acc / n as f64;
        let read = read_acc / n as f64;
        let fmag = cmd.fixed_rows::<3>(0).norm();
        let ferr = (read.fixed_rows::<3>(0) + cmd.fixed_rows::<3>(0)).norm();
        let terr = (read.fixed_rows::<3>(3) + cmd.fixed_rows::<3>(3)).norm();
        println!(
            "{name} lateral {lateral} N: commanded {:.3?}, read {:.3?}, force error {:.3} % of {:.2} N, torque error {:.5} Nm",
            cmd.as_slice(),
            read.as_slice(),
            100.0 * ferr / fmag,
            fmag,
            terr
        );
        assert!(d.insertion_depth() > obj.hole_depth_m - 1e-4, "{name}: not at the bottom");
        assert!(ferr <= 0.02 * fmag, "{name}: force error {ferr} N of {fmag} N");
        assert!(terr <= 0.02 * fmag * 0.02, "{name}: torque error {terr} Nm");
    }
}
