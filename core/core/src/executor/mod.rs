//! The shared 1 kHz executor: one loop for every task, on the real robot or in simulation.
//!
//! Each tick: read state and model from the driver; build the observation (F_ext, F_in, twist);
//! tick the tree, whose active primitive writes the command; resolve the feed-forward wrench
//! (the primitive's own, or the policy's through the filter); apply the control law; clamp to the
//! driver's torque and rate limits; send. The compute part (driver excluded) is timed into a
//! fixed histogram. Nothing in the loop allocates, locks, logs or does I/O.
//!
//! The safety monitor ([`crate::safety`]) checks the measured state before the tree runs, the
//! command and feed-forward after it, and the whole commanded wrench before it becomes joint
//! torques. A trip, a fault or an error inside the trial starts the one defined stop (hold the
//! pose, ramp the feed-forward to zero), after which the trial ends with the named reason.

mod component_error;
mod disturbance;
mod end;
mod label_tree;
mod policy_runner;
mod policy_worker;
mod slot;
mod trace;
mod transitions;

pub use component_error::{Component, ComponentError};
pub use disturbance::DisturbanceSpec;
pub use end::{EndContext, EndReason};
pub use policy_runner::{PolicyStop, PolicyTiming, RealtimePolicy, VirtualPolicy};
pub use policy_worker::{CallError, PolicyWorker};
pub use slot::SeqSlot;
pub use trace::{Trace, TraceRow, TraceStatus};
pub use transitions::{Transition, Transitions};

use crate::command::{Command, FeedForward};
use crate::control_law::{LawInputs, TorqueLimits, cartesian_wrench, internal_wrench, torques_from_wrench};
use crate::delay::cap_damping;
use crate::driver::{DriverError, LinkReport, RobotDriver};
use crate::filter::Filter;
use crate::observation::{History, HolePose, Observation, ObservationHistory};
use crate::policy::{Policy, PolicyContext};
use crate::primitive::{Primitive, Status, TickContext};
use crate::robot::{RobotModel, RobotState};
use crate::safety::{Fault, Limit, Monitor, Peaks, SafetyLimits, Source, Trip, Violation};
use crate::script::{Condition, SignalValues, Signals};
use crate::spatial::{Damping, JointVector, Pose, Stiffness, Wrench, damping_for, diagonal6, rotate6};
use crate::stop::StopRequest;
use crate::success::{SuccessSpec, depth, goal_error};
use crate::timing::TickTimer;
use crate::tree::TreeRuntime;
use disturbance::Disturbance;
use label_tree::{LabelTree, LawSetting};
use std::sync::Arc;
use std::time::{Duration, Instant};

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
    /// What was running when the trial ended (node, primitive phase, time limit), for the
    /// end reason's full text ([`TrialOutcome::end_text`]).
    pub context: EndContext,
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
    /// The largest commanded and measured values of the trial (before any stop).
    pub peaks: Peaks,
    /// Ticks whose damping the executor capped for the driver's command delay
    /// ([`crate::delay`]); 0 on a driver without delay.
    pub damping_capped_ticks: u64,
    /// The link figures of a real robot's trial ([`RobotDriver::link_report`]).
    pub link: Option<LinkReport>,
}

/// Room for a trial's leaf and phase changes ([`Executor::transitions`]); more are counted, not
/// kept.
pub const MAX_TRANSITIONS: usize = 1024;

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
    /// Limits, reflexes and watchdogs.
    pub safety: SafetyLimits,
}

/// The executor and everything it owns for a run.
pub struct Executor {
    driver: Box<dyn RobotDriver>,
    tree: TreeRuntime,
    filter: Box<dyn Filter>,
    policy: Option<Box<dyn Policy>>,
    worker: Option<PolicyWorker>,
    success_condition: Option<Condition>,
    signals: Arc<Signals>,
    config: ExecutorConfig,
    loop_state: LoopState,
    trace: Trace,
    /// Leaf and phase changes of the last trial, for logs after it.
    transitions: Transitions,
    equivalent: Option<Equivalent>,
    label_tree: Option<LabelTree>,
    disturbance: Option<Disturbance>,
    /// The policy runs in real time only ([`Policy::needs_real_time`]); read before the policy
    /// moves onto its thread.
    policy_needs_real_time: bool,
    /// Checked every tick: a stop asked for from outside the loop.
    stop_request: Option<StopRequest>,
}

/// The reference of the equivalent action: the policy primitive whose own command (set-point,
/// impedance, zero feed-forward) the trial's commanded wrench is expressed against.
struct Equivalent {
    primitive: Box<dyn Primitive>,
    command: Command,
    started: bool,
}

impl TrialOutcome {
    /// Why it ended and what was running then ([`EndReason::describe`]).
    pub fn end_text(&self) -> String {
        self.reason.describe(&self.context, self.time_s, self.depth_m)
    }
}

/// State carried from tick to tick, preallocated.
struct LoopState {
    state: RobotState,
    model: RobotModel,
    history: ObservationHistory,
    /// TCP poses in the nominal hole frame, beside `history` (for models that take the pose).
    poses: History<HolePose>,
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
    monitor: Monitor,
    stop: Option<Stopping>,
    hold_stiffness: Stiffness,
    hold_damping: Damping,
    inference_deadline: Duration,
    action_age_ticks: u64,
    overruns_in_a_row: u32,
    /// The driver's command delay [ticks], for the damping cap.
    delay_ticks: u32,
    damping_capped_ticks: u64,
}

/// A stop in progress: hold `pose`, ramp the feed-forward from `from` to zero.
struct Stopping {
    reason: EndReason,
    pose: Pose,
    from: Wrench,
    done: u64,
    total: u64,
}

/// The end of one tick's computation.
struct TickResult {
    tau: JointVector,
    tree_status: Status,
    /// The stop finished this tick: the trial ends with this reason.
    end: Option<EndReason>,
}

/// The poses a policy may take beside its 36 inputs (the clock is its runner's).
fn policy_context(poses: &History<HolePose>) -> PolicyContext {
    let f32s = |p: HolePose| p.0.map(|v| v as f32);
    PolicyContext { clock_s: 0.0, pose: f32s(poses.current()), pose_prev: f32s(poses.previous()), tick: 0 }
}

fn trip_reason(t: Trip) -> EndReason {
    match t {
        Trip::Limit(v) => EndReason::SafetyStop(v),
        Trip::Fault(f) => EndReason::Fault(f),
    }
}

fn policy_stop_reason(stop: PolicyStop, period_s: f64, time_s: f64) -> EndReason {
    match stop {
        PolicyStop::Stalled(waited_s) => EndReason::Fault(Fault::PolicyStalled { waited_s }),
        PolicyStop::Lost => EndReason::Fault(Fault::PolicyLost),
        PolicyStop::Stale(ticks) => EndReason::Fault(Fault::ActionStale { age_s: ticks * period_s }),
        PolicyStop::NonFinite(axis) => EndReason::SafetyStop(Violation {
            limit: Limit::NonFinite,
            source: Source::Policy,
            axis: Some(axis),
            value: f64::NAN,
            bound: 0.0,
            time_s,
        }),
        PolicyStop::BadInput => EndReason::Error(ComponentError::message(
            Component::Policy,
            "observation is not finite; the policy was not called",
        )),
        PolicyStop::Failed(e) => {
            EndReason::Error(ComponentError::caused(Component::Policy, Some("policy"), e))
        }
    }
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
        let policy_needs_real_time = policy.as_ref().is_some_and(|p| p.needs_real_time());
        let stop_ticks = (config.safety.stop_ramp_s / info.period_s).ceil() as usize;
        let ticks = (config.time_limit_s / info.period_s).ceil() as usize + stop_ticks + 2;
        let mut trace = Trace::with_capacity(if config.record_trace { ticks } else { 0 });
        trace.leaf_labels = tree.leaf_labels();
        trace.node_labels = tree.def().nodes.iter().map(|n| (n.label.clone(), node_location(n))).collect();
        let loop_state = LoopState {
            state: RobotState::default(),
            model: RobotModel::default(),
            history: ObservationHistory::default(),
            poses: History::default(),
            command: Command::hold(Pose::identity()),
            hold_pose: None,
            tau_prev: JointVector::zeros(),
            filter_engaged: false,
            feed_forward: Wrench::zeros(),
            policy_output: Wrench::zeros(),
            limits: TorqueLimits { torque: info.torque_limit, step: info.torque_rate_limit * info.period_s },
            add_gravity: !info.adds_gravity,
            period_s: info.period_s,
            virtual_policy: VirtualPolicy::new(config.policy_timing, info.period_s),
            realtime_policy: None,
            timer: TickTimer::new(config.budget_ns),
            monitor: Monitor::new(config.safety.clone(), &config.hole, info.period_s),
            stop: None,
            hold_stiffness: diagonal6(&config.safety.hold_stiffness),
            hold_damping: damping_for(&diagonal6(&config.safety.hold_stiffness), 1.0),
            inference_deadline: Duration::from_secs_f64(config.safety.inference_deadline_s),
            action_age_ticks: (config.safety.action_age_s / info.period_s).ceil() as u64,
            overruns_in_a_row: 0,
            delay_ticks: info.command_delay_ticks,
            damping_capped_ticks: 0,
        };
        Self {
            driver,
            tree,
            filter,
            policy,
            worker: None,
            success_condition,
            signals,
            config,
            loop_state,
            trace,
            transitions: Transitions::with_capacity(MAX_TRANSITIONS),
            equivalent: None,
            label_tree: None,
            disturbance: None,
            policy_needs_real_time,
            stop_request: None,
        }
    }

    /// Stops the running trial, through the defined stop, when `stop` is requested (checked
    /// once a tick); the driver gets the flag too ([`RobotDriver::watch_stop`]).
    pub fn set_stop_request(&mut self, stop: StopRequest) {
        self.driver.watch_stop(&stop);
        self.stop_request = Some(stop);
    }

    /// The driver (for what it reports after a trial: [`RobotDriver::link_report`],
    /// [`RobotDriver::recent_states_csv`]).
    pub fn driver(&self) -> &dyn RobotDriver {
        self.driver.as_ref()
    }

    /// Computes the equivalent action of every tick into the trace
    /// ([`TraceRow::equivalent_action`]) against `reference`, a policy primitive (such as
    /// `policy_insert`) built with the policy tree's parameters: a_eq = R_tcp^T (F_cmd -
    /// F_ref), F_cmd the whole Cartesian wrench this trial sends (base frame), F_ref the wrench
    /// the control law gives for the reference's command with zero feed-forward. A policy that
    /// outputs a_eq under that primitive sends F_cmd again. The reference is ticked every tick
    /// (started on the first), beside the tree, and never drives the robot; it must not
    /// allocate in `tick` (policy_insert does not).
    pub fn set_equivalent_reference(&mut self, reference: Box<dyn Primitive>) {
        self.equivalent = Some(Equivalent {
            primitive: reference,
            command: Command::hold(Pose::identity()),
            started: false,
        });
    }

    /// Records the equivalent action against the reference ([`Executor::set_equivalent_reference`])
    /// from `tree`'s command instead of the executed one: the task's own tree drives (a learned
    /// policy's, say) and `tree` (the expert's) is ticked beside it, from the trial's start, on
    /// the same states, never driving. a_eq = R_tcp^T (F_label - F_ref), F_label the wrench the
    /// control law makes of `tree`'s command, feed-forward included: what the expert would have
    /// sent from the states the policy reaches (DAgger's labels). `tree` must not ask for the
    /// policy (the trial ends with an error if it does); a tick it writes no command keeps the
    /// last. Without a reference it does nothing.
    pub fn set_label_tree(&mut self, tree: TreeRuntime) {
        self.label_tree = Some(LabelTree::new(tree));
    }

    /// The signals the task's scripts read (a label tree's conditions are compiled against them).
    pub fn signals(&self) -> &Arc<Signals> {
        &self.signals
    }

    /// Adds a random wrench to the executed command in every later trial, while the primitives
    /// it does not skip are active (see [`DisturbanceSpec`]); seeded by each trial's world
    /// seed. The equivalent action is computed before it is added, so it stays the label of
    /// the undisturbed command. For recording demonstrations, not for evaluation.
    pub fn set_disturbance(&mut self, spec: DisturbanceSpec) {
        self.disturbance = Some(Disturbance::new(spec, &self.tree));
    }

    /// The trace of the last trial (empty unless `record_trace`).
    pub fn trace(&self) -> &Trace {
        &self.trace
    }

    /// The leaf and phase changes of the last trial (recorded whether or not `record_trace`).
    pub fn transitions(&self) -> &Transitions {
        &self.transitions
    }

    /// A leaf's label (`push_insert`), as the trace names it.
    pub fn leaf_label(&self, leaf: u32) -> &str {
        self.trace.leaf_labels.get(leaf as usize).map_or("?", String::as_str)
    }

    /// The tree.
    pub fn tree(&self) -> &TreeRuntime {
        &self.tree
    }

    /// Runs one trial from `seed`. Errors inside the trial end it and are reported in the
    /// outcome; only a driver that cannot start returns `Err`.
    pub fn run_trial(&mut self, seed: u64) -> Result<TrialOutcome, DriverError> {
        self.run_trial_seeded(seed, seed)
    }

    /// [`Executor::run_trial`] with the policy's sampling noise seeded apart: `seed` sets the
    /// world (the hole perturbation), `policy_seed` the policy, so repeated trials of one pose
    /// differ only in the policy's sampling. `run_trial(s)` is `run_trial_seeded(s, s)`.
    pub fn run_trial_seeded(&mut self, seed: u64, policy_seed: u64) -> Result<TrialOutcome, DriverError> {
        let setup = self.driver.start_trial(seed)?;
        let judged_hole = setup.true_hole.unwrap_or(self.config.hole);
        self.tree.reset();
        self.trace.clear();
        self.transitions.clear();
        if let Some(eq) = self.equivalent.as_mut() {
            eq.started = false;
        }
        if let Some(l) = self.label_tree.as_mut() {
            l.reset();
        }
        if let Some(d) = self.disturbance.as_mut() {
            d.reset(seed);
        }
        self.filter.reset(&Wrench::zeros());
        let simulated = self.driver.info().simulated;
        let mut early_end = None;
        if simulated && self.policy_needs_real_time {
            early_end = Some(EndReason::Error(ComponentError::message(
                Component::Policy,
                "the policy backend runs in real time only (beside a real robot driver, such as \
                 franka); this task's driver is simulated",
            )));
        } else if simulated {
            // Virtual time: the policy answers on its own thread, behind the inference deadline.
            if self.worker.is_none()
                && let Some(p) = self.policy.take()
            {
                self.worker = PolicyWorker::start(p);
                if self.worker.is_none() {
                    early_end = Some(EndReason::Error(ComponentError::message(
                        Component::Policy,
                        "the policy's thread could not be started",
                    )));
                }
            }
            if let Some(w) = self.worker.as_mut() {
                match w.reset(policy_seed, self.loop_state.inference_deadline) {
                    Ok(()) => {}
                    Err(CallError::Stalled(d)) => {
                        early_end =
                            Some(EndReason::Fault(Fault::PolicyStalled { waited_s: d.as_secs_f64() }));
                    }
                    Err(_) => early_end = Some(EndReason::Fault(Fault::PolicyLost)),
                }
            }
        } else {
            if let Some(w) = self.worker.take() {
                self.policy = w.into_policy();
            }
            if let Some(mut p) = self.policy.take() {
                p.reset(policy_seed);
                self.loop_state.realtime_policy = Some(RealtimePolicy::start(p));
            }
        }
        let ls = &mut self.loop_state;
        ls.history.clear();
        ls.poses.clear();
        ls.hold_pose = None;
        ls.filter_engaged = false;
        ls.feed_forward = Wrench::zeros();
        ls.policy_output = Wrench::zeros();
        ls.virtual_policy.reset();
        ls.timer = TickTimer::new(self.config.budget_ns);
        ls.monitor.reset();
        ls.stop = None;
        ls.overruns_in_a_row = 0;
        ls.damping_capped_ticks = 0;
        let limit_ticks = (self.config.time_limit_s / ls.period_s).round() as u64;
        let mut reason = early_end.clone().unwrap_or(EndReason::TimeLimit);
        let mut ticks = 0u64;
        let mut first = true;
        let mut start_pose = Pose::identity();
        // The last leaf that wrote the command and its phase: copies, so the loop stays
        // allocation-free; named after the trial.
        let mut last_leaf: Option<(u32, &'static str)> = None;
        // A stop that starts near the limit still runs to its end.
        while early_end.is_none() && (ticks < limit_ticks || self.loop_state.stop.is_some()) {
            let ls = &mut self.loop_state;
            if let Err(e) = self.driver.read(&mut ls.state, &mut ls.model) {
                reason = driver_end(e);
                break;
            }
            if first {
                start_pose = ls.state.pose;
                ls.command = Command::hold(ls.state.pose);
                if let Some(l) = self.label_tree.as_mut() {
                    l.start_at(ls.state.pose);
                }
                ls.tau_prev = self.driver.applied_torque().unwrap_or_else(|| {
                    ls.state.tau_measured
                        - if ls.add_gravity { JointVector::zeros() } else { ls.model.gravity }
                });
                first = false;
            }
            let time_s = ticks as f64 * ls.period_s;
            if ls.stop.is_none() && self.stop_request.as_ref().is_some_and(StopRequest::is_requested) {
                Self::begin_stop(ls, EndReason::Fault(Fault::StopRequested));
            }
            let t0 = Instant::now();
            let result = self.compute(time_s);
            if let Some(leaf) = self.tree.active_leaf() {
                let phase = self.tree.active_phase();
                self.transitions.note(time_s, leaf, phase);
                last_leaf = Some((leaf, phase));
            }
            let ls = &mut self.loop_state;
            let elapsed = t0.elapsed().as_nanos() as u64;
            // In virtual time the policy's inference is simulated: count the executor's own work.
            let own = elapsed.saturating_sub(ls.virtual_policy.policy_ns);
            ls.timer.record(own);
            if !simulated {
                ls.overruns_in_a_row = if own > self.config.budget_ns { ls.overruns_in_a_row + 1 } else { 0 };
                if ls.overruns_in_a_row >= self.config.safety.overruns_in_a_row {
                    let in_a_row = ls.overruns_in_a_row;
                    Self::begin_stop(ls, EndReason::Fault(Fault::Overruns { in_a_row }));
                }
            }
            if let Err(e) = self.driver.write(&result.tau) {
                reason = driver_end(e);
                break;
            }
            ticks += 1;
            if let Some(end) = result.end {
                reason = end;
                break;
            }
            if self.loop_state.stop.is_some() {
                continue;
            }
            let part = self.driver.held_part_pose().unwrap_or(self.loop_state.state.pose);
            if self.config.success.reached(&judged_hole, &part) {
                match self.extra_condition_holds() {
                    Ok(true) => {
                        reason = EndReason::Success;
                        break;
                    }
                    Ok(false) => {}
                    Err(e) => {
                        Self::begin_stop(
                            &mut self.loop_state,
                            EndReason::Fault(Fault::Condition { message: e.to_string() }),
                        );
                        continue;
                    }
                }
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
        self.trace.statuses_dropped += self.tree.status_changes_dropped();
        let link = self.driver.link_report();
        let ls = &mut self.loop_state;
        if let Some(rt) = ls.realtime_policy.take() {
            self.policy = rt.stop();
        }
        let part = self.driver.held_part_pose().unwrap_or(ls.state.pose);
        let err = goal_error(&judged_hole, &part, self.config.success.depth_m);
        let node = last_leaf.and_then(|(leaf, _)| self.tree.leaf_node(leaf));
        let context = EndContext {
            node: node.map(|n| n.label.clone()),
            node_path: node.map(node_location),
            phase: last_leaf.map(|(_, p)| p.to_string()).filter(|p| !p.is_empty()),
            time_limit_s: self.config.time_limit_s,
        };
        Ok(TrialOutcome {
            context,
            seed,
            success: reason == EndReason::Success,
            reason,
            time_s: ticks as f64 * ls.period_s,
            ticks,
            depth_m: depth(&judged_hole, &part),
            goal_error: err.into(),
            timer: ls.timer.clone(),
            inferences: ls.virtual_policy.inferences,
            start_pose,
            end_pose: ls.state.pose,
            judged_hole,
            peaks: ls.monitor.peaks,
            damping_capped_ticks: ls.damping_capped_ticks,
            link,
        })
    }

    fn extra_condition_holds(&mut self) -> Result<bool, crate::script::ScriptError> {
        match self.success_condition.as_mut() {
            None => Ok(true),
            Some(c) => c.check(),
        }
    }

    /// Sets the state and model the next [`Executor::compute_tick`] sees, bypassing the driver
    /// (for benchmarks of the compute path).
    pub fn set_state(&mut self, state: &RobotState, model: &RobotModel) {
        self.loop_state.state.clone_from(state);
        self.loop_state.model.clone_from(model);
    }

    /// One tick's computation on the current state: observation, tree, feed-forward, safety
    /// checks, control law, limits. Public so the benchmark can time it without a driver.
    /// `Err` once a stop is in progress, with the reason it will end with.
    pub fn compute_tick(&mut self, time_s: f64) -> Result<JointVector, EndReason> {
        let r = self.compute(time_s);
        match (&self.loop_state.stop, r.end) {
            (_, Some(end)) => Err(end),
            (Some(s), None) => Err(s.reason.clone()),
            (None, None) => Ok(r.tau),
        }
    }

    /// Starts the defined stop (the first reason wins): hold the pose where it tripped, ramp the
    /// feed-forward from its last value, clamped to the limits, to zero.
    fn begin_stop(ls: &mut LoopState, reason: EndReason) {
        if ls.stop.is_some() {
            return;
        }
        let lim = &ls.monitor.limits().feed_forward;
        let from = Wrench::from_fn(|i, _| {
            let x = ls.feed_forward[i];
            if x.is_finite() { x.clamp(-lim[i], lim[i]) } else { 0.0 }
        });
        let total = (ls.monitor.limits().stop_ramp_s / ls.period_s).ceil().max(1.0) as u64;
        ls.stop = Some(Stopping { reason, pose: ls.state.pose, from, done: 0, total });
    }

    /// The stop's command for this tick.
    fn stop_command(ls: &mut LoopState) {
        if let Some(s) = ls.stop.as_ref() {
            // Reaches zero on the stop's last tick.
            let left = 1.0 - ((s.done + 1) as f64 / s.total as f64).min(1.0);
            let mut cmd = Command::hold(s.pose);
            cmd.stiffness = ls.hold_stiffness;
            cmd.damping = ls.hold_damping;
            ls.command = cmd;
            ls.feed_forward = s.from * left;
            ls.policy_output = ls.feed_forward;
        }
    }

    fn compute(&mut self, time_s: f64) -> TickResult {
        let ls = &mut self.loop_state;
        ls.virtual_policy.policy_ns = 0;
        // Observation.
        let f_in = internal_wrench(&ls.model, &ls.state.tau_measured);
        let obs = Observation::new(&ls.state.external_wrench, &f_in, &ls.state.twist);
        ls.history.push(obs);
        let local = self.config.hole.inverse() * ls.state.pose;
        let hole_position = local.translation.vector;
        let rotation = local.rotation.scaled_axis();
        ls.poses.push(HolePose([
            hole_position.x,
            hole_position.y,
            hole_position.z,
            rotation.x,
            rotation.y,
            rotation.z,
        ]));
        let depth_m = hole_position.z;
        self.signals.publish(&SignalValues {
            time_s,
            depth_m,
            observation: Some(&obs.0),
            hole_position: [hole_position.x, hole_position.y, hole_position.z],
        });
        if ls.stop.is_none()
            && let Err(t) = ls.monitor.check_state(&ls.state, time_s)
        {
            Self::begin_stop(ls, trip_reason(t));
        }
        let mut tree_status = Status::Running;
        let tree_ticked = ls.stop.is_none();
        if tree_ticked {
            // Tree.
            let ctx = TickContext {
                time_s,
                dt_s: ls.period_s,
                state: &ls.state,
                observation: &obs,
                hole: &self.config.hole,
                depth_m,
            };
            match self.tree.tick(&ctx, &mut ls.command) {
                Ok(tick) => {
                    tree_status = tick.status;
                    if tick.wrote_command {
                        ls.hold_pose = None;
                    } else {
                        // Nobody commanded this cycle: hold where the robot is now.
                        let pose = *ls.hold_pose.get_or_insert(ls.state.pose);
                        ls.command = Command::hold(pose);
                    }
                }
                Err(e) => Self::begin_stop(ls, EndReason::Error(node_end(e))),
            }
        }
        if ls.stop.is_none() {
            // Feed-forward.
            let source = match ls.command.feed_forward {
                FeedForward::Wrench(w) => {
                    ls.feed_forward = w;
                    ls.policy_output = w;
                    ls.filter_engaged = false;
                    Source::Primitive
                }
                FeedForward::Policy => {
                    if !ls.filter_engaged {
                        // The hand-over. Start the filter where the feed-forward is now, so the
                        // switch is smooth, and the policy's clock at zero, so a policy taken on
                        // again (a retried insertion) starts as its demonstrations do.
                        self.filter.reset(&ls.feed_forward);
                        ls.filter_engaged = true;
                        ls.virtual_policy.hand_over();
                        if let Some(rt) = ls.realtime_policy.as_mut() {
                            rt.hand_over();
                        }
                    }
                    let input = ls.history.policy_input();
                    let context = policy_context(&ls.poses);
                    if ls.realtime_policy.is_none()
                        && self.worker.is_none()
                        && let Some(p) = self.policy.take()
                    {
                        // Ticks computed without `run_trial` (benchmarks) start the worker here.
                        self.worker = PolicyWorker::start(p);
                    }
                    let target = if let Some(rt) = ls.realtime_policy.as_mut() {
                        rt.tick(&input, &context, ls.action_age_ticks)
                    } else if let Some(w) = self.worker.as_mut() {
                        ls.virtual_policy.tick(w, ls.inference_deadline, time_s, &input, &context)
                    } else {
                        Err(PolicyStop::Failed(crate::error::PluginError::failed(
                            "a primitive asked for the policy, but the task names none",
                        )))
                    };
                    match target {
                        Err(e) => Self::begin_stop(ls, policy_stop_reason(e, ls.period_s, time_s)),
                        Ok(t) => {
                            ls.policy_output = t;
                            match self.filter.step(&t) {
                                Ok(ff) => ls.feed_forward = ff,
                                Err(e) => Self::begin_stop(
                                    ls,
                                    EndReason::Error(ComponentError::caused(
                                        Component::Filter,
                                        Some("filter"),
                                        e,
                                    )),
                                ),
                            }
                        }
                    }
                    Source::Filter
                }
            };
            if ls.stop.is_none()
                && let Err(v) = ls.monitor.check_command(&ls.command, &ls.feed_forward, source, time_s)
            {
                Self::begin_stop(ls, EndReason::SafetyStop(v));
            }
        }
        Self::stop_command(ls);
        // Control law: the whole commanded wrench, checked and clamped in the TCP frame.
        let r_tcp = ls.state.pose.rotation.to_rotation_matrix();
        let mut f_base = Wrench::zeros();
        let mut wrench_tcp = Wrench::zeros();
        let mut capped = false;
        for _ in 0..2 {
            // The command's damping, capped for the driver's delay: a copy, so the command the
            // primitive wrote (and the monitor checked) stays as written.
            let mut command = ls.command;
            capped |= cap_damping(
                &mut command.damping,
                command.pose.rotation.to_rotation_matrix().matrix(),
                &ls.model,
                ls.period_s,
                ls.delay_ticks,
            );
            f_base = cartesian_wrench(&LawInputs {
                state: &ls.state,
                model: &ls.model,
                command: &command,
                feed_forward: &ls.feed_forward,
                add_gravity: ls.add_gravity,
            });
            wrench_tcp = rotate6(&r_tcp.matrix().transpose(), &f_base);
            if ls.stop.is_some() {
                break;
            }
            match ls.monitor.check_wrench(&wrench_tcp, time_s) {
                Ok(()) => break,
                Err(v) => {
                    Self::begin_stop(ls, EndReason::SafetyStop(v));
                    Self::stop_command(ls);
                }
            }
        }
        if capped {
            ls.damping_capped_ticks += 1;
        }
        if ls.monitor.saturate(&mut wrench_tcp) {
            // Only a clamped wrench goes back through the rotation: an unclamped one is sent
            // exactly as the law computed it.
            f_base = rotate6(r_tcp.matrix(), &wrench_tcp);
        }
        // a_eq labels the command before the disturbance (the expert's intent, not the push).
        let f_intended = f_base;
        if ls.stop.is_none()
            && let Some(d) = self.disturbance.as_mut()
        {
            let push = d.sample(time_s, self.tree.active_leaf());
            if push != Wrench::zeros() {
                wrench_tcp += push;
                ls.monitor.saturate(&mut wrench_tcp);
                f_base = rotate6(r_tcp.matrix(), &wrench_tcp);
            }
        }
        let equivalent_action = match self.equivalent.as_mut() {
            None => None,
            Some(eq) => {
                let ctx = TickContext {
                    time_s,
                    dt_s: ls.period_s,
                    state: &ls.state,
                    observation: &obs,
                    hole: &self.config.hole,
                    depth_m,
                };
                let f_labelled = match self.label_tree.as_mut() {
                    None => Ok(f_intended),
                    Some(l) => {
                        let law = LawSetting {
                            model: &ls.model,
                            period_s: ls.period_s,
                            delay_ticks: ls.delay_ticks,
                            add_gravity: ls.add_gravity,
                        };
                        l.wrench(&ctx, &law).map(|mut f| {
                            // Saturated as the executed wrench is: the expert's command as sent.
                            let mut w = rotate6(&r_tcp.matrix().transpose(), &f);
                            if ls.monitor.saturate(&mut w) {
                                f = rotate6(r_tcp.matrix(), &w);
                            }
                            f
                        })
                    }
                };
                // A label tree that cannot say its command ends the trial (below), its rows NaN.
                let (f_labelled, label_error) = match f_labelled {
                    Ok(f) => (f, None),
                    Err(e) => (Wrench::from_element(f64::NAN), Some(e)),
                };
                let mut ticked = if eq.started { Ok(()) } else { eq.primitive.start(&ctx) };
                eq.started = true;
                if ticked.is_ok() {
                    ticked = eq.primitive.tick(&ctx, &mut eq.command).map(|_| ());
                }
                let row = match ticked {
                    Ok(()) => {
                        let mut command = eq.command;
                        cap_damping(
                            &mut command.damping,
                            command.pose.rotation.to_rotation_matrix().matrix(),
                            &ls.model,
                            ls.period_s,
                            ls.delay_ticks,
                        );
                        let f_ref = cartesian_wrench(&LawInputs {
                            state: &ls.state,
                            model: &ls.model,
                            command: &command,
                            feed_forward: &Wrench::zeros(),
                            add_gravity: ls.add_gravity,
                        });
                        Some(rotate6(&r_tcp.matrix().transpose(), &(f_labelled - f_ref)).into())
                    }
                    Err(e) => {
                        // A reference that cannot say its command ends the trial; its row holds
                        // NaN, so a dataset never holds a made-up a_eq.
                        Self::begin_stop(
                            ls,
                            EndReason::Error(ComponentError::caused(
                                Component::EquivalentReference,
                                Some("equivalent reference"),
                                e,
                            )),
                        );
                        Some([f64::NAN; 6])
                    }
                };
                if let Some(e) = label_error {
                    Self::begin_stop(ls, EndReason::Error(e));
                }
                row
            }
        };
        let mut tau = torques_from_wrench(&ls.model, &f_base, ls.add_gravity);
        ls.limits.apply(&mut tau, &ls.tau_prev);
        ls.tau_prev = tau;
        if self.config.record_trace {
            let p = ls.state.pose.translation.vector;
            let row = self.trace.rows.len() as u32;
            for c in self.tree.status_changes().iter().filter(|_| tree_ticked) {
                self.trace.push_status(TraceStatus { row, node: c.node, status: c.status });
            }
            let k = &ls.command.stiffness;
            self.trace.push(TraceRow {
                time_s,
                observation: obs.0,
                feed_forward: ls.feed_forward.into(),
                policy_output: ls.policy_output.into(),
                wrench: wrench_tcp.into(),
                leaf: if ls.stop.is_some() { -1 } else { self.tree.active_leaf().map_or(-1, |l| l as i32) },
                phase: if ls.stop.is_some() { "stop" } else { self.tree.active_phase() },
                depth_m,
                position_m: [p.x, p.y, p.z],
                hole_pose: ls.poses.current().0,
                stiffness: [k[(0, 0)], k[(1, 1)], k[(2, 2)], k[(3, 3)], k[(4, 4)], k[(5, 5)]],
                equivalent_action,
            });
        }
        let mut end = None;
        if let Some(s) = ls.stop.as_mut() {
            s.done += 1;
            if s.done >= s.total {
                end = Some(s.reason.clone());
            }
        }
        TickResult { tau, tree_status, end }
    }
}

/// A node's file name and key path there (`approach-contact.yaml root.sequence[1]`): key paths
/// alone repeat across subtree files.
fn node_location(n: &crate::tree::NodeDef) -> String {
    let file = n.source.file().file_name().map(|f| f.to_string_lossy().into_owned());
    format!("{} {}", file.unwrap_or_default(), n.path)
}

/// How a driver error ends a trial: the robot's own stop as a fault naming the robot's reason,
/// anything else as an error.
fn driver_end(e: DriverError) -> EndReason {
    match e {
        DriverError::Robot(reason) => EndReason::Fault(Fault::Robot { reason }),
        other => EndReason::Error(ComponentError::caused(Component::Driver, None, other)),
    }
}

/// How a tree leaf's error ends a trial: naming the leaf's kind and label, the located error
/// kept as the cause.
fn node_end(e: crate::tree::NodeError) -> ComponentError {
    let component = match e.leaf {
        crate::tree::FailedLeaf::Primitive => Component::Primitive,
        crate::tree::FailedLeaf::Script => Component::Script,
        crate::tree::FailedLeaf::Condition => Component::Condition,
    };
    let name = e.label.clone();
    ComponentError::caused(component, None, e).named(name)
}
