//! Connects, starts torque control, reads a few states with zero torque and prints what the
//! driver maps them to: `cargo run -p tacdiff-driver-franka --example probe -- HOST[:PORT] [key=value ...]`
//! (the keys are the driver's parameters; realtime=ignore for a simulator).

use tacdiff_core::driver::RobotDriver;
use tacdiff_core::params::{ParamValue, Params};
use tacdiff_core::robot::{RobotModel, RobotState};
use tacdiff_core::spatial::JointVector;
use tacdiff_driver_franka::{FrankaConfig, FrankaDriver, PARAMS};

fn main() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let address = args.next().ok_or("usage: probe HOST[:PORT] [key=value ...]")?;
    let mut p = Params::defaults(PARAMS);
    p.set("address", ParamValue::Text(address));
    for kv in args {
        let (k, v) = kv.split_once('=').ok_or_else(|| format!("{kv}: expected key=value"))?;
        let value = if v.starts_with('[') {
            let xs: Result<Vec<f64>, _> = v
                .trim_matches(|c| c == '[' || c == ']')
                .split(',')
                .map(|x| x.trim().parse::<f64>())
                .collect();
            ParamValue::Vector(xs.map_err(|e| format!("{k}: {e}"))?)
        } else if v == "true" || v == "false" {
            ParamValue::Bool(v == "true")
        } else {
            ParamValue::Text(v.to_string())
        };
        p.set(k, value);
    }
    let config = FrankaConfig::from_params(&p)?;
    let mut d = FrankaDriver::connect(&config).map_err(|e| e.to_string())?;
    println!("connected: FCI {}", d.fci_version());
    d.start_trial(0).map_err(|e| e.to_string())?;
    let mut s = RobotState::default();
    let mut m = RobotModel::default();
    for i in 0..5 {
        d.read(&mut s, &mut m).map_err(|e| e.to_string())?;
        if i == 0 {
            println!("q {:?}", s.q.as_slice());
            println!("dq {:?}", s.dq.as_slice());
            println!("pose {}", s.pose.to_homogeneous());
            println!("gravity {:?}", m.gravity.as_slice());
            println!("jacobian {}", m.jacobian);
        }
        d.write(&JointVector::zeros()).map_err(|e| e.to_string())?;
    }
    d.finish_trial();
    println!("stats {:?}", d.last_stats());
    Ok(())
}
