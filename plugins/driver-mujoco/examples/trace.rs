use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::path::PathBuf;
use tacdiff_core::driver::RobotDriver;
use tacdiff_core::robot::{RobotModel, RobotState};
use tacdiff_driver_mujoco::testkit::{Impedance, impedance_torque};
use tacdiff_driver_mujoco::{DriverConfig, MujocoDriver, ObjectSpec, panda};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).cloned().unwrap_or("cyl-s".into());
    let fx: f64 = args.get(2).and_then(|v| v.parse().ok()).unwrap_or(4.0);
    let fy: f64 = args.get(3).and_then(|v| v.parse().ok()).unwrap_or(3.0);
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../trees/objects");
    let hole = Isometry3::from_parts(
        Translation3::new(0.5, 0.05, 0.15),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
    );
    let obj = ObjectSpec::from_file(&root.join(format!("{name}.yaml"))).expect("o");
    let mut d = MujocoDriver::new(obj.clone(), hole, DriverConfig::unperturbed()).expect("d");
    let q = d.solve_ik(&(hole * Translation3::new(0.0, 0.0, 0.001)), &panda::Q_READY).expect("ik");
    d.start_at(&hole, &q, 0).expect("s");
    let mut s = RobotState::default();
    let mut m = RobotModel::default();
    d.read(&mut s, &mut m).expect("r");
    let mut imp =
        Impedance::new(hole * Translation3::new(0.0, 0.0, obj.hole_depth_m), s.q).with_axis_stiffness(0.0);
    if let Some(v) = std::env::var("KLIN").ok().and_then(|v| v.parse::<f64>().ok()) {
        for i in 0..2 {
            imp.stiffness[i] = v;
        }
    }
    if let Some(v) = std::env::var("KROT").ok().and_then(|v| v.parse::<f64>().ok()) {
        for i in 3..6 {
            imp.stiffness[i] = v;
        }
    }
    if let Some(v) = std::env::var("DROT").ok().and_then(|v| v.parse::<f64>().ok()) {
        for i in 3..6 {
            imp.damping[i] = v;
        }
    }
    if let Some(v) = std::env::var("DLIN").ok().and_then(|v| v.parse::<f64>().ok()) {
        for i in 0..3 {
            imp.damping[i] = v;
        }
    }
    imp.feed_forward_tcp[0] = fx;
    imp.feed_forward_tcp[1] = fy;
    imp.feed_forward_tcp[2] = 10.0;
    for k in 0..1200 {
        d.read(&mut s, &mut m).expect("r");
        let tau = impedance_torque(&imp, &s, &m);
        let every: usize = std::env::var("EVERY").ok().and_then(|v| v.parse().ok()).unwrap_or(25);
        if k % every == 0 {
            let p = d.peg_in_hole();
            println!(
                "k={k} xyz=({:.4},{:.4},{:.3})mm tilt={:.3}deg pen={:.4}mm ncon={} F={:.1?} tau={:.1?}",
                p.translation.x * 1e3,
                p.translation.y * 1e3,
                p.translation.z * 1e3,
                p.rotation.angle().to_degrees(),
                d.wall_penetration() * 1e3,
                d.contacts().len(),
                s.external_wrench.as_slice(),
                tau.as_slice()
            );
        }
        d.write(&tau).expect("w");
    }
}
