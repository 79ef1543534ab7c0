//! Wall-clock cost of one 1 ms control tick (read + impedance law + write = 4 MuJoCo substeps)
//! with the peg in contact inside the hole: pressed down and sideways against the walls.
//!
//! Run: `cargo run --release -p tacdiff-driver-mujoco --example tick_cost [object ...]`
//! (objects default to cuboid and cyl-s; names are files in trees/objects/; `--no-prefilter`
//! turns the exact cylinder-box pre-filter off for comparison).

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::path::PathBuf;
use std::time::Instant;
use tacdiff_core::driver::RobotDriver;
use tacdiff_core::robot::{RobotModel, RobotState};
use tacdiff_driver_mujoco::testkit::{Impedance, impedance_torque};
use tacdiff_driver_mujoco::{DriverConfig, MujocoDriver, ObjectSpec, panda};

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../trees/objects");
    let hole = Isometry3::from_parts(
        Translation3::new(0.5, 0.0, 0.15),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
    );
    let mut names: Vec<String> = std::env::args().skip(1).collect();
    if let Some(i) = names.iter().position(|a| a == "--no-prefilter") {
        names.remove(i);
        tacdiff_driver_mujoco::prefilter::set_enabled(false);
        println!("(cylinder-box pre-filter off)");
    }
    if names.is_empty() {
        names = vec!["cuboid".into(), "cyl-s".into()];
    }
    let ticks = 3000;
    println!(
        "{:<8} {:>10} {:>10} {:>10} {:>10} {:>10} {:>9} {:>9}",
        "object", "median_us", "p99_us", "mean_us", "rt_x_med", "rt_x_mean", "contacts", "depth_mm"
    );
    for name in names {
        let obj = ObjectSpec::from_file(&root.join(format!("{name}.yaml")))?;
        let mut d = MujocoDriver::new(obj.clone(), hole, DriverConfig::unperturbed())?;
        // Peg 3 mm inside the hole, pushed down 10 N and sideways 5 N against a wall.
        let start = hole * Translation3::new(0.0, 0.0, 0.003);
        let q0 = d.solve_ik(&start, &panda::Q_READY)?;
        d.start_at(&hole, &q0, 1)?;
        let mut s = RobotState::default();
        let mut m = RobotModel::default();
        d.read(&mut s, &mut m)?;
        let mut imp = Impedance::new(start, s.q).with_axis_stiffness(0.0);
        imp.feed_forward_tcp[0] = 5.0;
        imp.feed_forward_tcp[2] = 10.0;
        let mut times = Vec::with_capacity(ticks);
        let mut contacts = 0usize;
        for k in 0..ticks + 200 {
            let t0 = Instant::now();
            d.read(&mut s, &mut m)?;
            let tau = impedance_torque(&imp, &s, &m);
            d.write(&tau)?;
            let dt = t0.elapsed().as_secs_f64();
            if k >= 200 {
                times.push(dt * 1e6);
                contacts += d.contacts().len();
            }
        }
        let mean = times.iter().sum::<f64>() / times.len() as f64;
        times.sort_by(f64::total_cmp);
        let med = percentile(&times, 0.5);
        let p99 = percentile(&times, 0.99);
        println!(
            "{:<8} {:>10.1} {:>10.1} {:>10.1} {:>10.1} {:>10.1} {:>9.1} {:>9.3}",
            name,
            med,
            p99,
            mean,
            1000.0 / med,
            1000.0 / mean,
            contacts as f64 / ticks as f64,
            d.insertion_depth() * 1e3
        );
    }
    Ok(())
}
