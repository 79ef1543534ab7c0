//! Shared helpers of the driver's integration tests.
#![allow(dead_code, clippy::unwrap_used)]

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::path::PathBuf;
use tacdiff_core::driver::RobotDriver;
use tacdiff_core::robot::{RobotModel, RobotState};
use tacdiff_core::spatial::Pose;
use tacdiff_driver_mujoco::testkit::{Impedance, impedance_torque};
use tacdiff_driver_mujoco::{DriverConfig, MujocoDriver, ObjectSpec, panda};

pub const OBJECTS: [&str; 5] = ["cuboid", "key", "cyl-s", "cyl-l", "prism"];

pub fn objects_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../trees/objects")
}

pub fn object(name: &str) -> ObjectSpec {
    ObjectSpec::from_file(&objects_dir().join(format!("{name}.yaml"))).unwrap()
}

/// A hole in a table in front of the robot, z pointing down.
pub fn nominal_hole() -> Pose {
    Isometry3::from_parts(
        Translation3::new(0.5, 0.05, 0.15),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
    )
}

/// A driver with no perturbation, its arm placed so the TCP is at `tcp_in_hole` (hole frame).
pub fn driver_at(name: &str, tcp_in_hole: &Pose) -> MujocoDriver {
    let hole = nominal_hole();
    let mut d = MujocoDriver::new(object(name), hole, DriverConfig::unperturbed()).unwrap();
    let q = d.solve_ik(&(hole * tcp_in_hole), &panda::Q_READY).unwrap();
    d.start_at(&hole, &q, 0).unwrap();
    d
}

/// Runs `ticks` of the impedance law `imp` (updated by `f` each tick), returning the last state.
pub fn run(
    d: &mut MujocoDriver,
    imp: &mut Impedance,
    ticks: usize,
    mut f: impl FnMut(usize, &MujocoDriver, &RobotState, &mut Impedance),
) -> (RobotState, RobotModel) {
    let mut s = RobotState::default();
    let mut m = RobotModel::default();
    for k in 0..ticks {
        d.read(&mut s, &mut m).unwrap();
        f(k, d, &s, imp);
        let tau = impedance_torque(imp, &s, &m);
        d.write(&tau).unwrap();
    }
    d.read(&mut s, &mut m).unwrap();
    (s, m)
}

pub fn in_hole(x: f64, y: f64, z: f64) -> Pose {
    Isometry3::translation(x, y, z)
}
