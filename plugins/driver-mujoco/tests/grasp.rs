//! The grasp that can slip (doc/simulation.md): with `grasp_force_n` set, the peg is held by the
//! fingers' dry friction about its own axis instead of being welded to the hand. In the scene
//! only when set, with the slip torque mu F_g w; the arm's state stays the nominal TCP; and a peg
//! held in its hole turns in the fingers when the arm twists it harder than that, where a welded
//! peg jams the arm.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use mujoco_rs::prelude::MjModel;
use nalgebra::{UnitQuaternion, Vector3};
use tacdiff_core::driver::RobotDriver;
use tacdiff_core::params::{ParamValue, Params};
use tacdiff_driver_mujoco::scene::{GRASP_YAW_JOINT, scene_xml};
use tacdiff_driver_mujoco::testkit::Impedance;
use tacdiff_driver_mujoco::{DriverConfig, MujocoDriver, PARAMS, export_scene_for, panda};

fn gripped(force: f64) -> DriverConfig {
    DriverConfig { grasp_force_n: force, ..DriverConfig::unperturbed() }
}

#[test]
fn the_grasp_joint_is_in_the_scene_only_when_a_grasp_force_is_set() {
    let o = object("cuboid");
    assert!(!scene_xml(&o, &nominal_hole(), None).contains(GRASP_YAW_JOINT));
    let cfg = gripped(70.0);
    // 0.3 x 70 N x 25 mm (the cuboid's width across the fingers).
    let slip = cfg.grasp_yaw_slip_nm(&o);
    assert!((slip - 0.525).abs() < 1e-12, "slip torque {slip}");
    let mut params = Params::defaults(PARAMS);
    params.set("grasp_force_n", ParamValue::Scalar(70.0));
    let xml = export_scene_for(&o, &nominal_hole(), &params).unwrap();
    assert!(xml.contains(&format!("name=\"{GRASP_YAW_JOINT}\"")), "no grasp joint in\n{xml}");
    assert!(xml.contains("frictionloss=\"0.525"), "slip torque not in the scene");
    // The exported scene loads, its start keyframe holding the grasp's yaw too.
    MjModel::from_xml_string(&xml).unwrap();
    // Only a grasp that can slip reports a held-part pose apart from the TCP.
    assert!(MujocoDriver::new(o.clone(), nominal_hole(), cfg).unwrap().held_part_pose().is_some());
    assert!(
        MujocoDriver::new(o, nominal_hole(), DriverConfig::unperturbed()).unwrap().held_part_pose().is_none()
    );
}

/// The cuboid 5 mm deep in its aligned hole; the arm told to turn the TCP by 0.05 rad about
/// the hole axis at 800 Nm/rad for 0.5 s. Returns the TCP's yaw (the hand's) and the peg's,
/// relative to the hole [rad], and the largest F/T torque about the axis [Nm].
fn twist_in_hole(cfg: DriverConfig) -> (f64, f64, f64) {
    let h = nominal_hole();
    let mut d = MujocoDriver::new(object("cuboid"), h, cfg).unwrap();
    let start = h * in_hole(0.0, 0.0, 0.005);
    let q = d.solve_ik(&start, &panda::Q_READY).unwrap();
    d.start_at(&h, &q, 0).unwrap();
    let turned = start * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.05);
    let mut imp = Impedance::new(turned, q);
    imp.stiffness[5] = 800.0;
    imp.damping[5] = 2.0 * 800f64.sqrt();
    let mut peak: f64 = 0.0;
    run(&mut d, &mut imp, 500, |_, _, s, _| peak = peak.max(s.external_wrench[5].abs()));
    let yaw = |p: &tacdiff_core::spatial::Pose| (h.inverse() * p).rotation.scaled_axis().z;
    (yaw(&d.tcp_pose()), yaw(&d.peg_pose()), peak)
}

#[test]
fn a_peg_held_in_its_hole_turns_in_the_fingers_and_a_welded_one_jams_the_arm() {
    let (hand_w, peg_w, tz_w) = twist_in_hole(DriverConfig::unperturbed());
    let (hand_s, peg_s, tz_s) = twist_in_hole(gripped(70.0));
    println!(
        "twisted 0.05 rad in the hole: welded hand {hand_w:.4} peg {peg_w:.4} rad, largest F/T t_z {tz_w:.2} Nm; \
         gripped at 70 N: hand {hand_s:.4} peg {peg_s:.4} rad, largest F/T t_z {tz_s:.3} Nm"
    );
    assert!((hand_w - peg_w).abs() < 1e-9, "a welded peg turns with the hand");
    assert!(hand_w.abs() < 0.01, "the hole should stop a welded peg's hand, turned {hand_w} rad");
    assert!(tz_w > 5.0, "a jammed welded peg carries the arm's torque, read {tz_w} Nm");
    assert!(hand_s > 0.04, "the hand should turn while the peg slips, turned {hand_s} rad");
    assert!(peg_s.abs() < 0.01, "the hole should keep the gripped peg aligned, turned {peg_s} rad");
    assert!((tz_s - 0.525).abs() < 0.15, "a slipping grasp passes its slip torque, read {tz_s} Nm");
}
