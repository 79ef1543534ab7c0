//! The optional fidelity physics (doc/simulation.md). Edge breaks (chamfers) on the peg's tip and
//! the hole's entry: in the scene only when set, rejected with file, line and field when out of
//! range, and doing what a chamfer does: a peg off the axis by more than the clearance but less
//! than the chamfer slides in under a push, where with sharp edges it stays on the lip. The
//! Panda's Coulomb joint friction: in the scene only when on, and holding a joint against a
//! torque below it.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use nalgebra::Translation3;
use tacdiff_core::driver::RobotDriver;
use tacdiff_core::robot::{RobotModel, RobotState};
use tacdiff_core::spatial::JointVector;
use tacdiff_driver_mujoco::scene::{hole_boxes, scene_xml};
use tacdiff_driver_mujoco::testkit::Impedance;
use tacdiff_driver_mujoco::{DriverConfig, MujocoDriver, ObjectSpec, panda};

fn config(peg: f64, hole: f64) -> DriverConfig {
    DriverConfig { peg_chamfer_m: peg, hole_chamfer_m: hole, ..DriverConfig::unperturbed() }
}

#[test]
fn chamfers_are_in_the_scene_only_when_set() {
    for name in ["cuboid", "cyl-s", "prism"] {
        let sharp = object(name);
        let xml = scene_xml(&sharp, &nominal_hole(), None);
        assert!(!xml.contains("peg_tip"), "{name}: sharp peg has a chamfered tip");
        assert!(hole_boxes(&sharp).iter().all(|b| b.tilt == 0.0), "{name}: sharp hole has bevels");

        let d = MujocoDriver::new(sharp.clone(), nominal_hole(), config(0.0002, 0.0002)).unwrap();
        let o = d.object();
        assert_eq!((o.peg_chamfer_m, o.hole_chamfer_m), (0.0002, 0.0002));
        let xml = scene_xml(o, &nominal_hole(), None);
        assert!(xml.contains("mesh=\"peg_tip\""), "{name}: no chamfered tip in\n{xml}");
        let sides = match name {
            "cuboid" => 4,
            "prism" => 8,
            _ => 48,
        };
        let bevels: Vec<_> = hole_boxes(o).into_iter().filter(|b| b.tilt != 0.0).collect();
        assert_eq!(bevels.len(), sides, "{name}: one bevel per side of the hole");
        // A bevel's inner face is the 45-degree plane through (side, depth c) and (side + c, 0):
        // its box lies below the top surface.
        for b in &bevels {
            assert!(b.pos[2] - b.half[0] * b.tilt.sin() - b.half[2] * b.tilt.cos() >= -1e-12);
        }
        // The peg's straight part is shorter by the chamfer and the tip fills the rest.
        let tip = tacdiff_driver_mujoco::scene::peg_tip(o).unwrap();
        assert!(tip.centroid_z < 0.0 && tip.centroid_z > -0.0002, "{name}: tip centroid {}", tip.centroid_z);
    }
}

/// The cuboid 0.15 mm off the axis (three times its half clearance), 0.5 mm above the entry,
/// pushed down with 10 N under a lateral spring towards where it is: final depth.
fn depth_after_push(peg: f64, hole: f64) -> f64 {
    let h = nominal_hole();
    let mut d = MujocoDriver::new(object("cuboid"), h, config(peg, hole)).unwrap();
    let start = h * in_hole(0.00015, 0.0, -0.0005);
    let q = d.solve_ik(&start, &panda::Q_READY).unwrap();
    d.start_at(&h, &q, 0).unwrap();
    let mut imp = Impedance::new(h * Translation3::new(0.00015, 0.0, 0.01), q).with_axis_stiffness(0.0);
    run(&mut d, &mut imp, 1500, |k, _, _, imp| {
        if k == 0 {
            imp.feed_forward_tcp[2] = 10.0;
        }
    });
    d.finish_trial();
    d.insertion_depth()
}

#[test]
fn a_chamfer_guides_an_off_axis_peg_in_and_a_sharp_edge_does_not() {
    let sharp = depth_after_push(0.0, 0.0);
    let peg = depth_after_push(0.0002, 0.0);
    let hole = depth_after_push(0.0, 0.0002);
    let both = depth_after_push(0.0002, 0.0002);
    println!(
        "depth after 1.5 s [mm]: sharp {:.3}, peg chamfer {:.3}, hole chamfer {:.3}, both {:.3}",
        sharp * 1e3,
        peg * 1e3,
        hole * 1e3,
        both * 1e3
    );
    assert!(sharp < 0.0002, "sharp edges: the peg should rest on the lip, got {sharp} m");
    for (what, z) in [("peg", peg), ("hole", hole), ("both", both)] {
        assert!(z > 0.005, "{what} chamfer 0.2 mm: the peg should slide in, got {z} m");
    }
}

#[test]
fn bad_chamfers_are_rejected_with_file_line_and_field() {
    let good = std::fs::read_to_string(objects_dir().join("cuboid.yaml")).unwrap();
    let e =
        ObjectSpec::from_yaml(&format!("{good}peg_chamfer_m: -0.001\n"), "c.yaml").unwrap_err().to_string();
    let line = good.lines().count() + 1;
    assert!(e.starts_with(&format!("c.yaml:{line}:1: field `peg_chamfer_m`")), "{e}");
    let e =
        ObjectSpec::from_yaml(&format!("{good}hole_chamfer_m: 0.02\n"), "c.yaml").unwrap_err().to_string();
    assert!(e.contains("hole_chamfer_m") && e.contains(&format!("c.yaml:{line}:1")), "{e}");
    let key = std::fs::read_to_string(objects_dir().join("key.yaml")).unwrap();
    let e =
        ObjectSpec::from_yaml(&format!("{key}peg_chamfer_m: 0.0002\n"), "k.yaml").unwrap_err().to_string();
    assert!(e.contains("not for key"), "{e}");
    // Through the driver's parameters: a setup error that names the parameter, no panic.
    let e =
        MujocoDriver::new(object("cuboid"), nominal_hole(), config(0.009, 0.0)).err().unwrap().to_string();
    assert!(e.contains("peg_chamfer_m"), "{e}");
}

/// Joint 7 turned by 0.1 Nm beyond gravity compensation for 0.3 s: how far it moves [rad].
fn joint7_travel(friction: f64) -> f64 {
    let h = nominal_hole();
    let cfg = DriverConfig { joint_coulomb_friction: friction, ..DriverConfig::unperturbed() };
    let mut d = MujocoDriver::new(object("cuboid"), h, cfg).unwrap();
    let q = d.solve_ik(&(h * in_hole(0.0, 0.0, -0.02)), &panda::Q_READY).unwrap();
    d.start_at(&h, &q, 0).unwrap();
    let (mut s, mut m) = (RobotState::default(), RobotModel::default());
    let mut tau = JointVector::zeros();
    tau[6] = 0.1;
    for _ in 0..300 {
        d.read(&mut s, &mut m).unwrap();
        // Hold joints 1-6 with a joint-space spring so only joint 7 is free to turn.
        let mut t = tau;
        for i in 0..6 {
            t[i] = 200.0 * (q[i] - s.q[i]) - 5.0 * s.dq[i];
        }
        d.write(&t).unwrap();
    }
    d.read(&mut s, &mut m).unwrap();
    (s.q[6] - q[6]).abs()
}

#[test]
fn coulomb_joint_friction_is_in_the_scene_only_when_on_and_holds_below_breakaway() {
    use tacdiff_driver_mujoco::scene::{SceneOptions, scene_xml_with};
    let o = object("cuboid");
    assert!(!scene_xml(&o, &nominal_hole(), None).contains("frictionloss"));
    let on = scene_xml_with(
        &o,
        &nominal_hole(),
        None,
        &SceneOptions { joint_friction_scale: 1.0, ..SceneOptions::default() },
    );
    assert_eq!(on.matches("frictionloss=").count(), 7, "one per joint");
    assert!(on.contains("frictionloss=\"0.2109\""), "joint 7's f_c of Gaz et al. 2019");
    let free = joint7_travel(0.0);
    let held = joint7_travel(1.0);
    println!(
        "joint 7 under 0.1 Nm for 0.3 s: {free:.5} rad without friction, {held:.6} rad with f_c = 0.21 Nm"
    );
    assert!(free > 0.01, "without friction 0.1 Nm should turn joint 7, moved {free} rad");
    assert!(held < 0.1 * free, "with f_c = 0.21 Nm joint 7 should stay, moved {held} rad");
}
