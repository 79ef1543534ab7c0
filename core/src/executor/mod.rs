//! The shared 1 kHz executor: one loop for every task, on the real robot or in simulation.
//!
//! Each tick: read state and model from the driver; build the observation (F_ext, F_in, twist);
//! tick the tree, whose active primitive writes the command; resolve the feed-forward wrench
//! (the primitive's own, or the policy's through the filter); apply the control law; clamp to the
//! driver's torque and rate limits; send. The compute part (driver excluded) is timed into a
//! fixed histogram. Nothing in the loop allocates, locks, logs or does I/O; errors end the trial.

mod policy_runner;
mod slot;
mod trace;

pub use policy_runner::{PolicyTiming, RealtimePolicy, VirtualPolicy};
pub use slot::SeqSlot;
pub use trace::{Trace, TraceRow};

use crate::command::{Command, FeedForward};
use crate::control_law::{LawInputs, TorqueLimits, internal_wrench, joint_torques};
use crate::driver::{DriverError, RobotDriver};
use crate::filter::Filter;
use crate::observation::{Observation, ObservationHistory};
use crate::policy::Policy;
use crate::primitive::{Status, TickContext};
use crate::robot::{RobotModel, RobotState};
use crate::script::{Condition, SignalValues, Signals};
use crate::spatial::{JointVector, Pose, Wrench};
use crate::success::{SuccessSpec, depth, goal_error};
use crate::timing::TickTimer;
use crate::tree::TreeRuntime;
use serde::Serialize;
use std::sync::Arc;
use std::time::Instant;

/// Why a trial ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind", content = "detail")]
pub enum EndReason {
    /// The success predicate held.
    Success,
    /// The time limit passed first.
    TimeLimit,
    /// The tree failed.
    TreeFailed,
    /// The tree succeeded but the success predicate did not hold.
    TreeEndedShort,
    /// A primitive, script, policy, filter or the driver failed; the message says which.
    Error(String),
}

/// The result of one trial.
#[derive(Clone, Debug)]
pub struct TrialOutcome {
    /// Seed of the trial.
    pub seed: u64,
    /// Whether it succeeded.
    pub success: bool,
    /// Why it ended.
    pub reason: EndReason,
    /// Trial time at the end [s].
    pub time_s: f64,
    /// Control ticks run.
    pub ticks: u64,
    /// Final depth along the judged hole's axis [m].
    pub depth_m: f64,
    /// Final error against the goal pose (hole frame) [m, rad].
    pub goal_error: [f64; 6],
    /// Compute time per tick (driver excluded).
    pub timer: TickTimer,
    /// Policy inferences delivered (virtual time).
    pub inferences: u64,
    /// TCP pose at the first tick.
    pub start_pose: Pose,
    /// TCP pose at the end.
    pub end_pose: Pose,
    /// The hole the trial was judged against (the driver's true hole when it knows it).
    pub judged_hole: Pose,
}

/// What the executor runs besides its plugins.
#[derive(Clone, Debug)]
pub struct ExecutorConfig {
    /// Trial time limit [s].
    pub time_limit_s: f64,
    /// The nominal hole frame the skills use.
    pub hole: Pose,
    /// When a trial succeeds.
    pub success: SuccessSpec,
    /// Inference timing in virtual time.
    pub policy_timing: PolicyTiming,
    /// Keep a per-tick trace of each trial.
    pub record_trace: bool,
    /// A tick's compute budget for the overrun count [ns].
    pub budget_ns: u64,
}

/// The executor and everything it owns for a run.
pub struct Executor {
    driver: Box<dyn RobotDriver>,
    tree: TreeRuntime,
    filter: Box<dyn Filter>,
    policy: Option<Box<dyn Policy>>,
    success_condition: Option<Condition>,
    signals: Arc<Signals>,
    config: ExecutorConfig,
    loop_state: LoopState,
    trace: Trace,
}

/// State carried from tick to tick, preallocated.
struct LoopState {
    state: RobotState,
    model: RobotModel,
    history: ObservationHistory,
    command: Command,
    hold_pose: Option<Pose>,
    tau_prev: JointVector,
    filter_engaged: bool,
    feed_forward: Wrench,
    policy_output: Wrench,
    limits: TorqueLimits,
    add_gravity: bool,
    period_s: f64,
    virtual_policy: VirtualPolicy,
    realtime_policy: Option<RealtimePolicy>,
    timer: TickTimer,
}

/// The end of one tick's computation.
struct TickResult {
    tau: JointVector,
    tree_status: Status,
}

impl Executor {
    /// Assembles an executor. `success_condition` is the task's extra Rhai predicate, compiled
    /// on the same engine as `signals`.
    pub fn new(
        driver: Box<dyn RobotDriver>,
        tree: TreeRuntime,
        filter: Box<dyn Filter>,
        policy: Option<Box<dyn Policy>>,
        success_condition: Option<Condition>,
        signals: Arc<Signals>,
        config: ExecutorConfig,
    ) -> Self {
        let info = driver.info().clone();
        let ticks = (config.time_limit_s / info.period_s).ceil() as usize + 2;
        let mut trace = Trace::with_capacity(if config.record_trace { ticks } else { 0 });
        trace.leaf_labels = tree.leaf_labels();
        let loop_state = LoopState {
            state: RobotState::default(),
            model: RobotModel::default(),
            history: ObservationHistory::default(),
            command: Command::hold(Pose::identity()),
            hold_pose: None,
            tau_prev: JointVector::zeros(),
            filter_engaged: false,
            feed_forward: Wrench::zeros(),
            policy_output: Wrench::zeros(),
            limits: TorqueLimits { torque: info.torque_limit, step: info.torque_rate_limit * info.period_s },
            add_gravity: !info.adds_gravity,
            period_s: info.period_s,
            virtual_policy: VirtualPolicy::new(config.policy_timing),
            realtime_policy: None,
            timer: TickTimer::new(config.budget_ns),
        };
        Self { driver, tree, filter, policy, success_condition, signals, config, loop_state, trace }
    }

    /// The trace of the last trial (empty unless `record_trace`).
    pub fn trace(&self) -> &Trace {
        &self.trace
    }

    /// The tree.
    pub fn tree(&self) -> &TreeRuntime {
        &self.tree
    }

    /// Runs one trial from `seed`. Errors inside the trial end it and are reported in the
    /// outcome; only a driver that cannot start returns `Err`.
    pub fn run_trial(&mut self, seed: u64) -> Result<TrialOutcome, DriverError> {
        let setup = self.driver.start_trial(seed)?;
        let judged_hole = setup.true_hole.unwrap_or(self.config.hole);
        self.tree.reset();
        self.trace.clear();
        self.filter.reset(&Wrench::zeros());
        let simulated = self.driver.info().simulated;
        if let Some(p) = self.policy.as_mut() {
            p.reset(seed);
        }
        let ls = &mut self.loop_state;
        ls.history.clear();
        ls.hold_pose = None;
        ls.filter_engaged = false;
        ls.feed_forward = Wrench::zeros();
        ls.policy_output = Wrench::zeros();
        ls.virtual_policy.reset();
        ls.timer = TickTimer::new(self.config.budget_ns);
        if !simulated && let Some(p) = self.policy.take() {
            ls.realtime_policy = Some(RealtimePolicy::start(p));
        }
        let limit_ticks = (self.config.time_limit_s / ls.period_s).round() as u64;
        let mut reason = EndReason::TimeLimit;
        let mut ticks = 0u64;
        let mut first = true;
        let mut start_pose = Pose::identity();
        while ticks < limit_ticks {
            let ls = &mut self.loop_state;
            if let Err(e) = self.driver.read(&mut ls.state, &mut ls.model) {
                reason = EndReason::Error(e.to_string());
                break;
            }
            if first {
                start_pose = ls.state.pose;
                ls.command = Command::hold(ls.state.pose);
                ls.tau_prev = ls.state.tau_measured
                    - if ls.add_gravity { JointVector::zeros() } else { ls.model.gravity };
                first = false;
            }
            let time_s = ticks as f64 * ls.period_s;
            let t0 = Instant::now();
            let result = self.compute(time_s);
            let ls = &mut self.loop_state;
            ls.timer.record(t0.elapsed().as_nanos() as u64);
            let result = match result {
                Ok(r) => r,
                Err(msg) => {
                    reason = EndReason::Error(msg);
                    break;
                }
            };
            if let Err(e) = self.driver.write(&result.tau) {
                reason = EndReason::Error(e.to_string());
                break;
            }
            ticks += 1;
            if self.config.success.reached(&judged_hole, &self.loop_state.state.pose)
                && self.extra_condition_holds()
            {
                reason = EndReason::Success;
                break;
            }
            match result.tree_status {
                Status::Running => {}
                Status::Failure => {
                    reason = EndReason::TreeFailed;
                    break;
                }
                Status::Success => {
                    reason = EndReason::TreeEndedShort;
                    break;
                }
            }
        }
        self.driver.finish_trial();
        let ls = &mut self.loop_state;
        if let Some(rt) = ls.realtime_policy.take() {
            self.policy = rt.stop();
        }
        let err = goal_error(&judged_hole, &ls.state.pose, self.config.success.depth_m);
        Ok(TrialOutcome {
            seed,
            success: reason == EndReason::Success,
            reason,
            time_s: ticks as f64 * ls.period_s,
            ticks,
            depth_m: depth(&judged_hole, &ls.state.pose),
            goal_error: err.into(),
            timer: ls.timer.clone(),
            inferences: ls.virtual_policy.inferences,
            start_pose,
            end_pose: ls.state.pose,
            judged_hole,
        })
    }

    fn extra_condition_holds(&mut self) -> bool {
        self.success_condition.as_mut().is_none_or(|c| c.check().unwrap_or(false))
    }

    /// Sets the state and model the next [`Executor::compute`] sees, bypassing the driver (for
    /// benchmarks of the compute path).
    pub fn set_state(&mut self, state: &RobotState, model: &RobotModel) {
        self.loop_state.state.clone_from(state);
        self.loop_state.model.clone_from(model);
    }

    /// One tick's computation on the current state: observation, tree, feed-forward, control
    /// law, limits. Public so the benchmark can time it without a driver.
    pub fn compute_tick(&mut self, time_s: f64) -> Result<JointVector, String> {
        self.compute(time_s).map(|r| r.tau)
    }

    fn compute(&mut self, time_s: f64) -> Result<TickResult, String> {
        let ls = &mut self.loop_state;
        // Observation.
        let f_in = internal_wrench(&ls.model, &ls.state.tau_measured);
        let obs = Observation::new(&ls.state.external_wrench, &f_in, &ls.state.twist);
        ls.history.push(obs);
        let local = self.config.hole.inverse() * ls.state.pose;
        let hole_position = local.translation.vector;
        let depth_m = hole_position.z;
        self.signals.publish(&SignalValues {
            time_s,
            depth_m,
            observation: Some(&obs.0),
            hole_position: [hole_position.x, hole_position.y, hole_position.z],
        });
        // Tree.
        let ctx = TickContext {
            time_s,
            dt_s: ls.period_s,
            state: &ls.state,
            observation: &obs,
            hole: &self.config.hole,
            depth_m,
        };
        let tick = match self.tree.tick(&ctx, &mut ls.command) {
            Ok(t) => t,
            Err(d) => {
                ls.command = Command::hold(ls.state.pose);
                return Err(d.to_string());
            }
        };
        if tick.wrote_command {
            ls.hold_pose = None;
        } else {
            // Nobody commanded this cycle: hold where the robot is now.
            let pose = *ls.hold_pose.get_or_insert(ls.state.pose);
            ls.command = Command::hold(pose);
        }
        // Feed-forward.
        let mut policy_error = None;
        match ls.command.feed_forward {
            FeedForward::Wrench(w) => {
                ls.feed_forward = w;
                ls.policy_output = w;
                ls.filter_engaged = false;
            }
            FeedForward::Policy => {
                if !ls.filter_engaged {
                    // Start the filter where the feed-forward is now, so the switch is smooth.
                    self.filter.reset(&ls.feed_forward);
                    ls.filter_engaged = true;
                }
                let input = ls.history.policy_input();
                let target = if let Some(rt) = ls.realtime_policy.as_mut() {
                    rt.tick(&input)
                } else if let Some(p) = self.policy.as_deref_mut() {
                    ls.virtual_policy.tick(p, time_s, &input)
                } else {
                    Err(crate::plugin::PluginError::Failed(
                        "a primitive asked for the policy, but the task names none".into(),
                    ))
                };
                match target.and_then(|t| {
                    ls.policy_output = t;
                    self.filter.step(&t)
                }) {
                    Ok(ff) => ls.feed_forward = ff,
                    Err(e) => policy_error = Some(e),
                }
            }
        }
        if let Some(e) = policy_error {
            // Safe refusal: hold the current pose with no feed-forward, then end the trial.
            ls.command = Command::hold(ls.state.pose);
            ls.feed_forward = Wrench::zeros();
            return Err(format!("policy/filter: {e}"));
        }
        // Control law and limits.
        let mut tau = joint_torques(&LawInputs {
            state: &ls.state,
            model: &ls.model,
            command: &ls.command,
            feed_forward: &ls.feed_forward,
            add_gravity: ls.add_gravity,
        });
        ls.limits.apply(&mut tau, &ls.tau_prev);
        ls.tau_prev = tau;
        if self.config.record_trace {
            let p = ls.state.pose.translation.vector;
            self.trace.push(TraceRow {
                time_s,
                observation: obs.0,
                feed_forward: ls.feed_forward.into(),
                policy_output: ls.policy_output.into(),
                leaf: self.tree.active_leaf().map_or(-1, |l| l as i32),
                phase: self.tree.active_phase(),
                depth_m,
                position_m: [p.x, p.y, p.z],
            });
        }
        Ok(TickResult { tau, tree_status: tick.status })
    }
}
