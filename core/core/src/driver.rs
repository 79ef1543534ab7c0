//! The robot-driver plugin kind: the real Franka, a simulated Panda, or anything that reads a
//! state and takes joint torques every 1 ms.

use crate::error::PluginError;
use crate::params::{ParamSpec, Params};
use crate::robot::{RobotModel, RobotState};
use crate::spatial::{JointVector, Pose};
use crate::stop::StopRequest;
use serde::Serialize;
use thiserror::Error;

/// What the executor must know about a driver before it runs.
#[derive(Clone, Debug)]
pub struct DriverInfo {
    /// Plugin name, for logs.
    pub name: String,
    /// Control period [s] (0.001 for the Franka's 1 kHz loop).
    pub period_s: f64,
    /// Per-joint torque limit [Nm]; commands are clamped to it.
    pub torque_limit: JointVector,
    /// Torque rate limit [Nm/s]; each tick moves at most `rate * period_s` from the last command.
    pub torque_rate_limit: f64,
    /// Whether the robot adds gravity compensation itself (the real Franka does), so the control
    /// law must leave g(q) out of its command.
    pub adds_gravity: bool,
    /// Whether `write` advances simulated time (virtual clock) instead of the robot pacing the
    /// loop in real time.
    pub simulated: bool,
    /// Ticks between the state a command answers and the tick the robot starts applying it: 0
    /// when `write` applies the torque to the state `read` returned (the simulators), 1 on the
    /// Franka (the FCI applies a command in the cycle after the state it answers). The executor
    /// caps the damping at what a loop with this delay can carry ([`crate::delay`]).
    pub command_delay_ticks: u32,
}

/// A real robot's link figures for one trial: what reached whom in time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct LinkReport {
    /// Robot states received.
    pub ticks: u64,
    /// Robot ticks (1 ms each) whose state never reached this client (lost packets or a late
    /// read), counted from the gaps in the robot's own clock.
    pub lost_states: u64,
    /// States the executor answered more than one period after they arrived: the robot counts
    /// such a command as missing.
    pub late_replies: u64,
    /// Commands the robot reports it did not receive in time (each rise of the misses in its
    /// 100-command success-rate window; a lower bound): communication-constraint violations,
    /// whose run in a row makes the robot abort the motion.
    pub violations: u64,
    /// The lowest command success rate the robot reported (1: every command arrived).
    pub min_success_rate: f64,
}

impl std::fmt::Display for LinkReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} states, {} lost, {} late replies, {} communication-constraint violations, lowest command success rate {:.3}",
            self.ticks, self.lost_states, self.late_replies, self.violations, self.min_success_rate
        )
    }
}

impl LinkReport {
    /// Adds another trial's figures (the lowest success rate of both).
    pub fn merge(&mut self, other: &LinkReport) {
        self.ticks += other.ticks;
        self.lost_states += other.lost_states;
        self.late_replies += other.late_replies;
        self.violations += other.violations;
        self.min_success_rate = self.min_success_rate.min(other.min_success_rate);
    }
}

/// What a trial starts from.
#[derive(Clone, Debug)]
pub struct TrialSetup {
    /// The hole's true pose in the base frame, when the driver knows it (a simulator does). The
    /// success predicate is judged against it; skills only see the task's nominal hole.
    pub true_hole: Option<Pose>,
}

/// A driver failure. The executor stops the trial and reports it.
#[derive(Debug, Error)]
pub enum DriverError {
    /// The driver could not start or reset.
    #[error("driver setup failed: {0}")]
    Setup(String),
    /// The robot or simulator reported a fault during the trial.
    #[error("driver fault: {0}")]
    Fault(String),
    /// The robot itself ended the motion (a reflex, a limit of its own, a communication
    /// violation, a stop from another thread): the text is the robot's reason. The executor
    /// ends the trial with `EndReason::Fault(Fault::Robot)`, so reports name the robot, not
    /// the framework, as what stopped it.
    #[error("robot stopped the motion: {0}")]
    Robot(String),
}

/// A robot the executor can drive at 1 kHz.
///
/// Call order per trial: [`RobotDriver::start_trial`], then per tick [`RobotDriver::read`] and
/// [`RobotDriver::write`]. `read` of a real-time driver blocks until the robot's next tick; that
/// wait is the real-time clock. A simulated driver advances its world by one period in `write`.
pub trait RobotDriver: Send {
    /// Static facts about the robot.
    fn info(&self) -> &DriverInfo;
    /// Puts the robot (or the simulated world, perturbed from `seed`) in its start state.
    fn start_trial(&mut self, seed: u64) -> Result<TrialSetup, DriverError>;
    /// Reads the current state and model. Must not allocate.
    fn read(&mut self, state: &mut RobotState, model: &mut RobotModel) -> Result<(), DriverError>;
    /// Applies joint torques (already clamped to the limits) until the next tick. Must not
    /// allocate.
    fn write(&mut self, tau: &JointVector) -> Result<(), DriverError>;
    /// Ends the trial (a real robot stops its motion here).
    fn finish_trial(&mut self) {}
    /// The torque, without gravity, the robot applies from this client's commands when the
    /// trial starts, if it reports one (the Franka's tau_J_d): the executor's first rate-limit
    /// reference. Without it the executor takes tau_measured less g(q) when the robot adds
    /// gravity, which holds only where tau_measured is a torque sensor's reading.
    fn applied_torque(&self) -> Option<JointVector> {
        None
    }
    /// The link figures of the last trial, for a driver on a network link.
    fn link_report(&self) -> Option<LinkReport> {
        None
    }
    /// The robot states the driver kept from the last ticks of the last trial (a fixed ring
    /// buffer filled in the loop), as CSV text with a header, oldest first; written beside the
    /// trial's trace so a fault can be looked at after the fact.
    fn recent_states_csv(&self) -> Option<String> {
        None
    }
    /// Gives the driver the run's stop flag, which a real-time driver's control thread checks
    /// beside the executor (see [`StopRequest`]).
    fn watch_stop(&mut self, _stop: &StopRequest) {}
    /// Where the held part's frame (the TCP on the part) really is at the last `read`, when the
    /// driver knows it and it can differ from `RobotState::pose`: a simulated part that turns in
    /// the fingers. The success predicate and the reported depth judge this pose; the skills
    /// and policies see only `RobotState::pose`, as on a robot. Must not allocate.
    fn held_part_pose(&self) -> Option<Pose> {
        None
    }
}

/// Builds drivers of one kind from task parameters.
pub trait DriverFactory: Send + Sync {
    /// Name used in task files (`driver: {plugin: NAME}`).
    fn name(&self) -> &str;
    /// One-line description.
    fn description(&self) -> &str;
    /// Accepted parameters.
    fn params(&self) -> &[ParamSpec];
    /// Builds a driver. `context` carries the task's object and hole, which a simulator needs.
    fn create(&self, params: &Params, context: &DriverContext) -> Result<Box<dyn RobotDriver>, PluginError>;
}

/// Task facts a driver may need at construction.
#[derive(Clone, Debug)]
pub struct DriverContext {
    /// The object file named by the task, resolved to a path, if any.
    pub object_file: Option<std::path::PathBuf>,
    /// Nominal hole pose in the base frame.
    pub hole: Pose,
    /// Base seed of the run.
    pub seed: u64,
}
