//! The Franka driver for tacdiff: a real FR3 (FCI v10) or FER/Panda (FCI v5), through the
//! pure-Rust [franka-rs](https://crates.io/crates/franka-rs) client (Apache-2.0; its NOTICE
//! ships as `NOTICE-franka-rs`).
//!
//! - [`FrankaDriverFactory`] is the plugin (`driver: {plugin: franka, params: {address: ...}}`);
//!   it builds a [`FrankaDriver`], the core's `RobotDriver` on the robot's 1 kHz torque loop.
//! - The robot adds gravity compensation itself (`DriverInfo::adds_gravity == true`): the
//!   executor's control law leaves g(q) out, and the torques sent are the law's alone.
//! - Each tick maps the robot state to the core's: q, dq, tau_J, the TCP pose (the model's
//!   end-effector frame, set with `ee_xyz_m` / `ee_rpy_rad`), the base-frame twist J dq, the
//!   external wrench estimate K_F_ext_hat_K (stiffness frame = end effector), and the model's
//!   mass matrix, Coriolis, gravity, zero and body Jacobians.
//! - The robot's own stops (reflexes, its limits, a stop from another thread) end the trial as
//!   `fault: robot stopped the motion: <the robot's reason>`; non-finite torques are refused
//!   before sending; communication-constraint violations (robot ticks with no state at this
//!   client) are counted per trial ([`FrankaDriver::last_stats`], logged at the trial's end).
//!
//! See doc/franka.md for the hardware checklist.

pub mod config;
mod link;
mod recent;

pub use config::{FrankaConfig, PARAMS, READY_Q};
pub use link::{LinkError, LinkStats};

use link::{Link, LinkEnd, slot};
use recent::RecentStates;
use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};
use tacdiff_core::driver::{
    DriverContext, DriverError, DriverFactory, DriverInfo, LinkReport, RobotDriver, TrialSetup,
};
use tacdiff_core::params::{ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::robot::{RobotModel, RobotState};
use tacdiff_core::spatial::{Jacobian, JointMatrix, JointVector, Pose};
use tacdiff_core::stop::StopRequest;

/// Joint torque limits of FER and FR3 [Nm].
pub const TAU_MAX: [f64; 7] = [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0];
/// Torque-rate limit [Nm/s].
pub const TAU_RATE_MAX: f64 = 1000.0;
/// How long `read` waits for the robot's next state before calling the link lost [s]. The robot
/// sends one every 1 ms; 100 ms without one is far beyond the robot's own tolerance.
const STATE_TIMEOUT: Duration = Duration::from_millis(100);

/// The `franka` driver plugin.
#[derive(Clone, Copy, Debug, Default)]
pub struct FrankaDriverFactory;

impl DriverFactory for FrankaDriverFactory {
    fn name(&self) -> &str {
        "franka"
    }

    fn description(&self) -> &str {
        "A real Franka (FR3 over FCI v10, FER/Panda over FCI v5) through franka-rs: 1 kHz torque control, the robot adds gravity"
    }

    fn params(&self) -> &[ParamSpec] {
        PARAMS
    }

    fn create(&self, params: &Params, _context: &DriverContext) -> Result<Box<dyn RobotDriver>, PluginError> {
        let config = FrankaConfig::from_params(params).map_err(PluginError::Params)?;
        let driver = FrankaDriver::connect(&config).map_err(PluginError::from_cause)?;
        Ok(Box::new(driver))
    }
}

/// Stops the robot's motion from any thread (`Robot::stop`): the trial then ends with the
/// robot's reason.
#[derive(Clone)]
pub struct StopHandle {
    robot: Arc<franka::Robot>,
}

impl StopHandle {
    /// Stops the current motion.
    pub fn stop(&self) -> Result<(), String> {
        self.robot.stop().map_err(|e| e.to_string())
    }
}

/// Automatic error recovery outside any trial (`tacdiff robot recover`): connects without
/// configuring anything (a robot in a reflex may refuse setters) and clears the reflex. Returns
/// the negotiated FCI version. Gives up after `timeout` without an answer: an FCI that another
/// client holds accepts the connection and never answers it.
pub fn recover(address: &str, timeout: Duration) -> Result<String, DriverError> {
    let (tx, rx) = std::sync::mpsc::channel();
    let addr = address.to_string();
    // Detached: on a timeout it stays blocked in the connect until the process ends.
    thread::Builder::new()
        .name("franka-recover".into())
        .spawn(move || {
            let r =
                franka::Robot::with_options(&addr, franka::RobotOptions::new(franka::RealtimeConfig::Ignore))
                    .map_err(|e| DriverError::Setup(format!("cannot connect to the robot at {addr}: {e}")))
                    .and_then(|robot| {
                        robot.automatic_error_recovery().map_err(|e| {
                            DriverError::Fault(format!("automatic error recovery failed: {e}"))
                        })?;
                        Ok(format!("{:?}", robot.fci_version()))
                    });
            let _ = tx.send(r);
        })
        .map_err(|e| DriverError::Setup(format!("cannot start the recovery thread: {e}")))?;
    match rx.recv_timeout(timeout) {
        Ok(r) => r,
        Err(_) => Err(DriverError::Setup(format!(
            "no answer from the robot at {address} within {:.1} s; the FCI takes one client at a time: is another program (a running trial, a second tacdiff, Desk's own apps) connected to it?",
            timeout.as_secs_f64()
        ))),
    }
}

/// A connected Franka.
pub struct FrankaDriver {
    info: DriverInfo,
    link: Link,
    /// Sequence number of the last state read.
    seen: u64,
    /// Robot time of the trial's first state [s].
    t0: Option<f64>,
    running: bool,
    last_stats: LinkStats,
    buf: [f64; 49],
    /// The last states and commands of the trial, for [`RobotDriver::recent_states_csv`].
    recent: RecentStates,
    /// Null-space joint damping [Nms/rad], with the last state's Jacobian and joint velocity.
    nullspace_damping: f64,
    jacobian: Jacobian,
    dq: JointVector,
}

impl FrankaDriver {
    /// Connects to the robot and configures it (collision thresholds, frames, payload).
    pub fn connect(config: &FrankaConfig) -> Result<Self, LinkError> {
        let link = Link::connect(config)?;
        tracing::info!("franka: connected to {} over FCI {}", config.address, link.fci_version);
        Ok(Self {
            info: DriverInfo {
                name: "franka".into(),
                period_s: 0.001,
                torque_limit: JointVector::from_column_slice(&TAU_MAX),
                // The executor's limiter and this driver's agree, so the law's view of what was
                // sent stays true.
                torque_rate_limit: config.torque_rate_nm_s.min(TAU_RATE_MAX),
                adds_gravity: true,
                simulated: false,
                command_delay_ticks: config.command_delay_ticks,
            },
            link,
            seen: 0,
            t0: None,
            running: false,
            last_stats: LinkStats::default(),
            buf: [0.0; 49],
            recent: RecentStates::new(),
            nullspace_damping: config.nullspace_damping,
            jacobian: Jacobian::zeros(),
            dq: JointVector::zeros(),
        })
    }

    /// A handle that stops the motion from another thread.
    pub fn stop_handle(&self) -> StopHandle {
        StopHandle { robot: self.link.robot() }
    }

    /// Automatic error recovery after a reflex (`tacdiff robot recover`); outside a trial.
    pub fn recover(&self) -> Result<(), DriverError> {
        self.link.recover().map_err(|e| DriverError::Fault(format!("automatic error recovery failed: {e}")))
    }

    /// The link statistics of the last finished trial (of the running one while it runs).
    pub fn last_stats(&self) -> LinkStats {
        if self.running { self.link.exchange.stats() } else { self.last_stats }
    }

    /// The FCI version and server version negotiated.
    pub fn fci_version(&self) -> &str {
        &self.link.fci_version
    }

    fn end_error(&self) -> DriverError {
        match self.link.exchange.end_reason() {
            Some(LinkEnd::Robot(r)) => DriverError::Robot(r),
            Some(LinkEnd::Link(r)) => DriverError::Fault(format!("communication with the robot lost: {r}")),
            Some(LinkEnd::Stopped) => DriverError::Fault(format!(
                "stop requested: the control thread ended the motion with zero torque, the executor had not within {:.1} s",
                link::STOP_GRACE.as_secs_f64()
            )),
            None => DriverError::Fault("the motion ended".into()),
        }
    }
}

impl RobotDriver for FrankaDriver {
    fn info(&self) -> &DriverInfo {
        &self.info
    }

    fn start_trial(&mut self, _seed: u64) -> Result<TrialSetup, DriverError> {
        if self.running {
            self.finish_trial();
        }
        self.seen = self.link.exchange.state_seq();
        self.t0 = None;
        self.recent.clear();
        self.link.start().map_err(DriverError::Setup)?;
        self.running = true;
        // A real robot cannot know where the hole truly is: trials are judged against the
        // task's nominal hole.
        Ok(TrialSetup { true_hole: None })
    }

    fn read(&mut self, state: &mut RobotState, model: &mut RobotModel) -> Result<(), DriverError> {
        let ex = &self.link.exchange;
        let want = self.seen + 1;
        let since = Instant::now();
        let mut spins = 0u32;
        while ex.state_seq() < want {
            if ex.ended() {
                return Err(self.end_error());
            }
            if spins < 200 {
                std::hint::spin_loop();
                spins += 1;
            } else {
                thread::park_timeout(Duration::from_micros(200));
            }
            if since.elapsed() > STATE_TIMEOUT {
                return Err(DriverError::Fault(
                    "communication with the robot lost: no state for 100 ms".into(),
                ));
            }
        }
        self.seen = ex.state_seq();
        let t = ex.get1(slot::TIME);
        let t0 = *self.t0.get_or_insert(t);
        state.time_s = t - t0;
        ex.get(slot::Q, state.q.as_mut_slice());
        ex.get(slot::DQ, state.dq.as_mut_slice());
        ex.get(slot::TAU, state.tau_measured.as_mut_slice());
        ex.get(slot::POSE, &mut self.buf[..16]);
        state.pose = pose_from_column_major(&self.buf[..16]);
        ex.get(slot::FEXT, state.external_wrench.as_mut_slice());
        ex.get(slot::MASS, &mut self.buf);
        model.mass = JointMatrix::from_column_slice(&self.buf);
        ex.get(slot::CORIOLIS, model.coriolis.as_mut_slice());
        ex.get(slot::GRAVITY, model.gravity.as_mut_slice());
        ex.get(slot::JAC, &mut self.buf[..42]);
        model.jacobian = Jacobian::from_column_slice(&self.buf[..42]);
        ex.get(slot::JBODY, &mut self.buf[..42]);
        model.body_jacobian = Jacobian::from_column_slice(&self.buf[..42]);
        state.twist = model.jacobian * state.dq;
        self.jacobian = model.jacobian;
        self.dq = state.dq;
        let row = self.recent.next_row();
        row[0] = state.time_s;
        row[1..8].copy_from_slice(state.q.as_slice());
        row[8..15].copy_from_slice(state.dq.as_slice());
        row[15..22].copy_from_slice(state.tau_measured.as_slice());
        ex.get(slot::TAU_D, &mut row[22..29]);
        row[36..42].copy_from_slice(state.external_wrench.as_slice());
        row[42..45].copy_from_slice(state.pose.translation.vector.as_slice());
        row[45] = ex.get1(slot::RATE);
        Ok(())
    }

    fn write(&mut self, tau: &JointVector) -> Result<(), DriverError> {
        if let Some(i) = tau.iter().position(|v| !v.is_finite()) {
            return Err(DriverError::Fault(format!(
                "non-finite torque command refused before sending (joint {}: {})",
                i + 1,
                tau[i]
            )));
        }
        let ex = &self.link.exchange;
        if ex.ended() {
            return Err(self.end_error());
        }
        let mut t = [0.0; 7];
        t.copy_from_slice(tau.as_slice());
        if self.nullspace_damping > 0.0 {
            let ns = nullspace_damping(&self.jacobian, &self.dq, self.nullspace_damping);
            for (a, b) in t.iter_mut().zip(ns.iter()) {
                *a += b;
            }
        }
        self.recent.current_row()[29..36].copy_from_slice(&t);
        ex.answer(self.seen, &t);
        self.link.link_thread.unpark();
        Ok(())
    }

    fn finish_trial(&mut self) {
        if !self.running {
            return;
        }
        let ex = &self.link.exchange;
        ex.request_finish();
        self.link.link_thread.unpark();
        let since = Instant::now();
        while !ex.ended() && since.elapsed() < Duration::from_secs(1) {
            thread::park_timeout(Duration::from_millis(1));
        }
        self.running = false;
        self.last_stats = ex.stats();
        tracing::info!("franka: {}", self.last_stats);
    }

    fn applied_torque(&self) -> Option<JointVector> {
        let mut t = [0.0; 7];
        self.link.exchange.get(slot::TAU_D, &mut t);
        Some(JointVector::from_column_slice(&t))
    }

    fn link_report(&self) -> Option<LinkReport> {
        Some(self.last_stats())
    }

    fn recent_states_csv(&self) -> Option<String> {
        Some(self.recent.csv())
    }

    fn watch_stop(&mut self, stop: &StopRequest) {
        // Set once per connection: the executor hands over its flag before the first trial.
        let _ = self.link.exchange.stop.set(stop.clone());
    }
}

/// -(I - J^T (J J^T)^-1 J) D dq: joint damping projected so that it exerts no static wrench at
/// the TCP (the kinematic null-space projector). Zero where J J^T is singular.
fn nullspace_damping(jacobian: &Jacobian, dq: &JointVector, damping: f64) -> JointVector {
    let v = -dq * damping;
    match (jacobian * jacobian.transpose()).cholesky() {
        Some(c) => v - jacobian.transpose() * c.solve(&(jacobian * v)),
        None => JointVector::zeros(),
    }
}

/// A column-major homogeneous 4x4 as a pose (the rotation re-orthonormalised).
fn pose_from_column_major(m: &[f64]) -> Pose {
    let r = nalgebra::Matrix3::new(m[0], m[4], m[8], m[1], m[5], m[9], m[2], m[6], m[10]);
    let rot = nalgebra::UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(r));
    Pose::from_parts(nalgebra::Translation3::new(m[12], m[13], m[14]), rot)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nullspace_damping_exerts_no_wrench_at_the_tcp() {
        let j = Jacobian::from_fn(|r, c| ((r * 7 + c) as f64 * 0.61).sin() + if r == c { 1.5 } else { 0.0 });
        let dq = JointVector::from_column_slice(&[0.3, -0.1, -0.3, 0.05, 0.1, 0.08, -0.1]);
        let tau = nullspace_damping(&j, &dq, 2.0);
        // No TCP wrench: the least-squares F with J^T F = tau, (J J^T)^-1 J tau, is zero.
        let f = (j * j.transpose()).cholesky().expect("full rank").solve(&(j * tau));
        assert!(f.norm() < 1e-9, "{f}");
        // It opposes the self-motion: power dq^T tau is negative.
        assert!(dq.dot(&tau) < 0.0);
    }

    #[test]
    fn column_major_pose() {
        // Rz(90 deg), translation (1, 2, 3).
        let m = [0.0, 1.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 2.0, 3.0, 1.0];
        let p = pose_from_column_major(&m);
        let x = p.rotation * nalgebra::Vector3::x();
        assert!((x - nalgebra::Vector3::y()).norm() < 1e-9, "{x}");
        assert_eq!(p.translation.vector, nalgebra::Vector3::new(1.0, 2.0, 3.0));
    }
}
