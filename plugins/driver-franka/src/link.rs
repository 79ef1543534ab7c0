//! The control thread that owns the franka-rs [`Robot`] and its torque-control handle, and the
//! lock-free hand-over between it and the executor's thread.
//!
//! Why a thread of its own: franka-rs's `ActiveTorqueControl` borrows the robot and holds its
//! control lock (`!Send`), while the core's `RobotDriver` must be `Send`; and franka-rs raises
//! only the thread that constructs the robot to real-time priority. So this thread constructs
//! the robot (after pinning itself), runs the 1 kHz `read_once` / `write_once` loop, and hands
//! each state to the executor and each torque command back through atomics: the two threads
//! strictly alternate (state published, torques answered), so plain release/acquire sequence
//! numbers are enough and neither side ever takes a lock or allocates per tick.

use crate::config::{FrankaConfig, ModelSource, Realtime};
use franka::{
    ControllerMode, Frame, FrankaError, JointPositions, Model, RealtimeConfig, Robot, RobotOptions,
    RobotState, Torques,
};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::sync::{Arc, Mutex, OnceLock};
use std::thread::{self, JoinHandle, Thread};
use std::time::{Duration, Instant};
use tacdiff_core::stop::StopRequest;

/// Offsets of the per-tick values in [`Exchange::slots`].
pub(crate) mod slot {
    /// Robot time [s].
    pub const TIME: usize = 0;
    /// q [rad].
    pub const Q: usize = 1;
    /// dq [rad/s].
    pub const DQ: usize = 8;
    /// tau_J [Nm].
    pub const TAU: usize = 15;
    /// O_T_EE, column-major.
    pub const POSE: usize = 22;
    /// K_F_ext_hat_K [N, Nm].
    pub const FEXT: usize = 38;
    /// Mass matrix, column-major.
    pub const MASS: usize = 44;
    /// Coriolis torques.
    pub const CORIOLIS: usize = 93;
    /// Gravity torques.
    pub const GRAVITY: usize = 100;
    /// Zero Jacobian of the EE, column-major 6x7.
    pub const JAC: usize = 107;
    /// Body Jacobian of the EE, column-major 6x7.
    pub const JBODY: usize = 149;
    /// tau_J_d: the torque the robot applies from the last command, without gravity [Nm].
    pub const TAU_D: usize = 191;
    /// control_command_success_rate.
    pub const RATE: usize = 198;
    /// Total.
    pub const LEN: usize = 199;
}

/// How the motion ended, when it did not end on the executor's request.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum LinkEnd {
    /// The robot ended it (reflex, own limit, stop): its reason.
    Robot(String),
    /// The link failed (network, protocol, no command from the executor).
    Link(String),
    /// A stop was requested and the executor had not ended the motion [`STOP_GRACE`] later:
    /// the control thread ended it with zero torque.
    Stopped,
}

/// How long after a stop request the control thread waits for the executor's defined stop
/// (hold, ramp, finish) before it ends the motion itself with zero torque: beyond the longest
/// stop ramp the safety limits allow (1 s).
pub(crate) const STOP_GRACE: Duration = Duration::from_millis(1500);

/// Per-trial link statistics (see [`tacdiff_core::driver::LinkReport`] for each field).
pub type LinkStats = tacdiff_core::driver::LinkReport;

/// The shared hand-over state.
pub(crate) struct Exchange {
    slots: [AtomicU64; slot::LEN],
    tau: [AtomicU64; 7],
    /// Sequence number of the last published state.
    state_seq: AtomicU64,
    /// Sequence number of the state the last torque command answers.
    cmd_seq: AtomicU64,
    /// The motion is over (the reason, if it was not asked for, is in `end`).
    ended: AtomicBool,
    /// The executor asks to finish the motion.
    finish: AtomicBool,
    /// Written once when the motion ends; read once after `ended`.
    end: Mutex<Option<LinkEnd>>,
    ticks: AtomicU64,
    missed: AtomicU64,
    late: AtomicU64,
    violations: AtomicU64,
    min_rate: AtomicU64,
    /// The run's stop flag, set once by the executor ([`tacdiff_core::stop::StopRequest`]).
    pub(crate) stop: OnceLock<StopRequest>,
}

impl Exchange {
    fn new() -> Self {
        Self {
            slots: [const { AtomicU64::new(0) }; slot::LEN],
            tau: [const { AtomicU64::new(0) }; 7],
            state_seq: AtomicU64::new(0),
            cmd_seq: AtomicU64::new(0),
            ended: AtomicBool::new(true),
            finish: AtomicBool::new(false),
            end: Mutex::new(None),
            ticks: AtomicU64::new(0),
            missed: AtomicU64::new(0),
            late: AtomicU64::new(0),
            violations: AtomicU64::new(0),
            min_rate: AtomicU64::new(1f64.to_bits()),
            stop: OnceLock::new(),
        }
    }

    fn put(&self, at: usize, values: &[f64]) {
        for (s, v) in self.slots[at..at + values.len()].iter().zip(values) {
            s.store(v.to_bits(), Ordering::Relaxed);
        }
    }

    /// Copies `out.len()` values from `at`.
    pub(crate) fn get(&self, at: usize, out: &mut [f64]) {
        for (o, s) in out.iter_mut().zip(&self.slots[at..]) {
            *o = f64::from_bits(s.load(Ordering::Relaxed));
        }
    }

    /// One value.
    pub(crate) fn get1(&self, at: usize) -> f64 {
        f64::from_bits(self.slots[at].load(Ordering::Relaxed))
    }

    pub(crate) fn state_seq(&self) -> u64 {
        self.state_seq.load(Ordering::Acquire)
    }

    pub(crate) fn ended(&self) -> bool {
        self.ended.load(Ordering::Acquire)
    }

    /// Answers state `seq` with torques.
    pub(crate) fn answer(&self, seq: u64, tau: &[f64; 7]) {
        for (s, v) in self.tau.iter().zip(tau) {
            s.store(v.to_bits(), Ordering::Relaxed);
        }
        self.cmd_seq.store(seq, Ordering::Release);
    }

    pub(crate) fn request_finish(&self) {
        self.finish.store(true, Ordering::Release);
    }

    /// Why the motion ended, if the executor did not ask for it.
    pub(crate) fn end_reason(&self) -> Option<LinkEnd> {
        self.end.lock().map(|g| g.clone()).unwrap_or_else(|p| p.into_inner().clone())
    }

    pub(crate) fn stats(&self) -> LinkStats {
        LinkStats {
            ticks: self.ticks.load(Ordering::Relaxed),
            lost_states: self.missed.load(Ordering::Relaxed),
            late_replies: self.late.load(Ordering::Relaxed),
            violations: self.violations.load(Ordering::Relaxed),
            min_success_rate: f64::from_bits(self.min_rate.load(Ordering::Relaxed)),
        }
    }

    fn set_end(&self, end: Option<LinkEnd>) {
        match self.end.lock() {
            Ok(mut g) => *g = end,
            Err(p) => *p.into_inner() = end,
        }
        self.ended.store(true, Ordering::Release);
    }
}

/// Requests to the control thread (never inside a trial's tick loop).
enum Request {
    /// Move to the start pose if configured, start torque control, run the loop until the
    /// motion ends. Replies once torque control runs (or why it could not start).
    Start { executor: Thread, reply: Sender<Result<(), String>> },
    /// Automatic error recovery.
    Recover { reply: Sender<Result<(), String>> },
}

/// The driver's handle on the control thread.
pub(crate) struct Link {
    pub(crate) exchange: Arc<Exchange>,
    robot: Arc<Robot>,
    requests: Option<Sender<Request>>,
    thread: Option<JoinHandle<()>>,
    pub(crate) link_thread: Thread,
    pub(crate) fci_version: String,
}

/// How long connecting and configuring may take before the robot is called unreachable [s].
/// An FCI answers in milliseconds; one that another client holds accepts the connection and
/// never answers the handshake.
pub(crate) const CONNECT_TIMEOUT: Duration = Duration::from_secs(10);

/// The error of a robot that accepted the connection and did not answer.
pub(crate) fn no_answer(address: &str) -> String {
    format!(
        "cannot connect to the robot at {address}: no answer within {} s; the FCI takes one client at a time: is another program (a running trial, a second `tacdiff`, Desk's own apps) connected to it?",
        CONNECT_TIMEOUT.as_secs()
    )
}

/// Why the link could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// Connecting or configuring the robot failed.
    #[error("{0}")]
    Setup(String),
}

impl Link {
    /// Spawns the control thread, which pins itself, connects and configures the robot.
    pub(crate) fn connect(config: &FrankaConfig) -> Result<Self, LinkError> {
        let exchange = Arc::new(Exchange::new());
        let (ready_tx, ready_rx) = channel::<Result<(Arc<Robot>, String), String>>();
        let (req_tx, req_rx) = channel::<Request>();
        let cfg = config.clone();
        let ex = exchange.clone();
        let thread = thread::Builder::new()
            .name("franka-control".into())
            .spawn(move || {
                let setup = connect_on_this_thread(&cfg);
                match setup {
                    Ok((robot, model)) => {
                        let version =
                            format!("{:?} (server version {})", robot.fci_version(), robot.server_version());
                        let robot = Arc::new(robot);
                        if ready_tx.send(Ok((robot.clone(), version))).is_err() {
                            return;
                        }
                        serve(&robot, &model, &cfg, &ex, &req_rx);
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                    }
                }
            })
            .map_err(|e| LinkError::Setup(format!("cannot start the control thread: {e}")))?;
        let link_thread = thread.thread().clone();
        match ready_rx.recv_timeout(CONNECT_TIMEOUT) {
            Ok(Ok((robot, fci_version))) => Ok(Self {
                exchange,
                robot,
                requests: Some(req_tx),
                thread: Some(thread),
                link_thread,
                fci_version,
            }),
            Ok(Err(e)) => {
                let _ = thread.join();
                Err(LinkError::Setup(e))
            }
            // The thread stays blocked in the connect; it holds nothing of this process's.
            Err(RecvTimeoutError::Timeout) => Err(LinkError::Setup(no_answer(&config.address))),
            Err(RecvTimeoutError::Disconnected) => {
                let _ = thread.join();
                Err(LinkError::Setup("the control thread ended before connecting".into()))
            }
        }
    }

    /// The robot, for a stop from another thread.
    pub(crate) fn robot(&self) -> Arc<Robot> {
        self.robot.clone()
    }

    /// Starts a trial's torque control; returns once the loop runs.
    pub(crate) fn start(&self) -> Result<(), String> {
        let (tx, rx) = channel();
        self.request(Request::Start { executor: thread::current(), reply: tx })?;
        rx.recv().map_err(|_| "the control thread ended".to_string())?
    }

    /// Automatic error recovery (outside a trial).
    pub(crate) fn recover(&self) -> Result<(), String> {
        let (tx, rx) = channel();
        self.request(Request::Recover { reply: tx })?;
        rx.recv().map_err(|_| "the control thread ended".to_string())?
    }

    fn request(&self, r: Request) -> Result<(), String> {
        self.requests
            .as_ref()
            .ok_or_else(|| "the control thread is gone".to_string())?
            .send(r)
            .map_err(|_| "the control thread ended".to_string())
    }
}

impl Drop for Link {
    fn drop(&mut self) {
        // Ends a motion still running, then lets the thread's request loop see the closed channel.
        self.exchange.request_finish();
        self.link_thread.unpark();
        self.requests = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Pins and raises this thread, then connects and configures the robot and loads the model.
fn connect_on_this_thread(cfg: &FrankaConfig) -> Result<(Robot, Model), String> {
    if let Some(cpu) = cfg.cpu {
        franka::realtime::pin_current_thread_to_cpu(cpu)
            .map_err(|e| format!("cpu: cannot pin the control thread to CPU {cpu}: {e}"))?;
    }
    let rt = match cfg.realtime {
        Realtime::Enforce => RealtimeConfig::Enforce,
        Realtime::Ignore => RealtimeConfig::Ignore,
    };
    let robot = Robot::with_options(&cfg.address, RobotOptions::new(rt))
        .map_err(|e| format!("cannot connect to the robot at {}: {e}", cfg.address))?;
    if cfg.rt_priority > 0 {
        franka::realtime::set_current_thread_scheduler_priority(cfg.rt_priority)
            .map_err(|e| format!("rt_priority: cannot set SCHED_FIFO priority {}: {e}", cfg.rt_priority))?;
    }
    robot
        .set_collision_behavior_simple(cfg.torque_lower, cfg.torque_upper, cfg.force_lower, cfg.force_upper)
        .map_err(|e| format!("the robot refused the collision thresholds: {e}"))?;
    robot
        .set_ee(cfg.ne_t_ee())
        .map_err(|e| format!("the robot refused the end-effector frame (ee_xyz_m, ee_rpy_rad): {e}"))?;
    if cfg.load_mass_kg > 0.0 {
        let [ix, iy, iz] = cfg.load_inertia;
        robot
            .set_load(cfg.load_mass_kg, cfg.load_com_m, [ix, 0.0, 0.0, 0.0, iy, 0.0, 0.0, 0.0, iz])
            .map_err(|e| {
                format!("the robot refused the payload (load_mass_kg, load_com_m, load_inertia_kg_m2): {e}")
            })?;
    }
    let model = match cfg.model {
        ModelSource::Robot => {
            robot.load_model().map_err(|e| format!("cannot load the robot's model: {e}"))?
        }
        ModelSource::Fer => Model::native_fer(),
    };
    Ok((robot, model))
}

/// The control thread's request loop.
fn serve(robot: &Robot, model: &Model, cfg: &FrankaConfig, ex: &Exchange, requests: &Receiver<Request>) {
    while let Ok(r) = requests.recv() {
        match r {
            Request::Recover { reply } => {
                let _ = reply.send(robot.automatic_error_recovery().map_err(|e| e.to_string()));
            }
            Request::Start { executor, reply } => {
                ex.finish.store(false, Ordering::Release);
                ex.ticks.store(0, Ordering::Relaxed);
                ex.missed.store(0, Ordering::Relaxed);
                ex.late.store(0, Ordering::Relaxed);
                ex.violations.store(0, Ordering::Relaxed);
                ex.min_rate.store(1f64.to_bits(), Ordering::Relaxed);
                if cfg.move_to_start
                    && let Err(e) = move_to_with_retry(robot, cfg)
                {
                    let _ = reply.send(Err(format!("the move to start_q failed: {e}")));
                    continue;
                }
                if cfg.move_to_start {
                    settle(robot);
                }
                let end = torque_loop(robot, model, cfg, ex, &executor, &reply);
                ex.set_end(end);
                executor.unpark();
            }
        }
    }
}

/// Tries of the start move.
const START_MOVE_TRIES: u32 = 3;

/// The start move; after a reflex (a few lost packets on a loaded host make the robot see an
/// acceleration step in the set-points) it recovers and tries again from where the arm
/// stopped, [`START_MOVE_TRIES`] times in all. There is no contact in this move, so another
/// try is safe; measured against franka-sim on a loaded 2-core host, one retry was not always
/// enough (1 start of 10 failed twice).
fn move_to_with_retry(robot: &Robot, cfg: &FrankaConfig) -> Result<(), FrankaError> {
    let mut tries = 1;
    loop {
        match move_to(robot, &cfg.start_q, cfg.start_speed_rad_s) {
            Err(FrankaError::Control(c)) if tries < START_MOVE_TRIES => {
                tracing::warn!(
                    "franka: the move to start_q was aborted ({}); recovering and retrying ({tries} of {START_MOVE_TRIES})",
                    c.message
                );
                robot.automatic_error_recovery()?;
                tries += 1;
            }
            other => return other,
        }
    }
}

/// A joint-space move to `goal` on a quintic time law (zero velocity and acceleration at both
/// ends, so the robot's jerk limits hold), peak speed `speed` [rad/s].
fn move_to(robot: &Robot, goal: &[f64; 7], speed: f64) -> Result<(), FrankaError> {
    let mut start: Option<[f64; 7]> = None;
    let mut duration = 0.0;
    let mut t = 0.0;
    robot.control_joint_positions(
        |state, period| {
            t += period.as_secs_f64();
            let q0 = *start.get_or_insert_with(|| {
                let dmax = state.q_d.iter().zip(goal).map(|(a, b)| (b - a).abs()).fold(0.0, f64::max);
                // The quintic's peak speed is 15/8 of the mean.
                duration = (1.875 * dmax / speed).max(0.5);
                state.q_d
            });
            let s = (t / duration).clamp(0.0, 1.0);
            let blend = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
            let mut q = q0;
            for i in 0..7 {
                q[i] += (goal[i] - q0[i]) * blend;
            }
            let mut out = JointPositions::new(q);
            out.motion_finished = s >= 1.0;
            out
        },
        ControllerMode::JointImpedance,
        true,
        franka::DEFAULT_CUTOFF_FREQUENCY,
    )
}

/// Waits (at most 2 s) until the arm is still after the start move: the robot's joint
/// controller converges behind the last set-point, and a trial that starts while the arm still
/// drifts begins with a damping torque step.
fn settle(robot: &Robot) {
    let since = Instant::now();
    while since.elapsed() < Duration::from_secs(2) {
        match robot.read_once() {
            Ok(s) if s.dq.iter().all(|v| v.abs() < 0.005) => return,
            Ok(_) => {}
            Err(_) => return,
        }
    }
}

/// The trial's 1 kHz loop. Returns why the motion ended (`None`: the executor finished it).
fn torque_loop(
    robot: &Robot,
    model: &Model,
    cfg: &FrankaConfig,
    ex: &Exchange,
    executor: &Thread,
    reply: &Sender<Result<(), String>>,
) -> Option<LinkEnd> {
    let mut ctl = match robot.start_torque_control() {
        Ok(c) => c,
        Err(e) => {
            let _ = reply.send(Err(format!("the robot refused torque control: {e}")));
            return Some(classify(&e));
        }
    };
    ex.ended.store(false, Ordering::Release);
    let _ = reply.send(Ok(()));
    let mut last_sent: Option<[f64; 7]> = None;
    let mut prev_ms: Option<u64> = None;
    let mut observer = cfg.observer_gain.map(Observer::new);
    let mut last_time_ms: Option<u64> = None;
    let mut stop_since: Option<Instant> = None;
    let mut prev_misses: Option<u64> = None;
    let stop = ex.stop.get();
    loop {
        let (state, _) = match ctl.read_once() {
            Ok(s) => s,
            Err(e) => return Some(classify(&e)),
        };
        let now_ms = (state.time.as_secs_f64() * 1e3).round() as u64;
        if let Some(last) = last_time_ms
            && now_ms > last + 1
        {
            ex.missed.fetch_add(now_ms - last - 1, Ordering::Relaxed);
        }
        last_time_ms = Some(now_ms);
        ex.ticks.fetch_add(1, Ordering::Relaxed);
        let rate = state.control_command_success_rate;
        // The robot's rate is over its last 100 commands; before 100 ticks of this motion it
        // still counts cycles from before the motion started (franka-sim reports 0 there).
        if ex.ticks.load(Ordering::Relaxed) > 100
            && rate < f64::from_bits(ex.min_rate.load(Ordering::Relaxed))
        {
            ex.min_rate.store(rate.to_bits(), Ordering::Relaxed);
        }
        // The misses in the robot's 100-command window; a rise is a command it has just
        // missed (a miss leaving the window at the same tick hides one: a lower bound).
        let misses = ((1.0 - rate.clamp(0.0, 1.0)) * 100.0).round() as u64;
        if let Some(prev) = prev_misses
            && misses > prev
        {
            ex.violations.fetch_add(misses - prev, Ordering::Relaxed);
        }
        prev_misses = Some(misses);
        let dt_s = last_time_ms.zip(prev_ms).map_or(0.001, |(now, prev)| (now - prev) as f64 * 1e-3);
        prev_ms = last_time_ms;
        let applied = last_sent.unwrap_or(state.tau_J_d);
        publish(ex, model, &state, observer.as_mut().map(|o| (o, &applied, dt_s)));
        let seq = ex.state_seq.load(Ordering::Relaxed) + 1;
        ex.state_seq.store(seq, Ordering::Release);
        executor.unpark();

        // Wait for the executor's answer to this state.
        let waited = Instant::now();
        let mut spins = 0u32;
        loop {
            if ex.cmd_seq.load(Ordering::Acquire) == seq {
                if waited.elapsed() > Duration::from_millis(1) {
                    ex.late.fetch_add(1, Ordering::Relaxed);
                }
                break;
            }
            if stop_since.is_none() && stop.is_some_and(StopRequest::is_requested) {
                stop_since = Some(Instant::now());
            }
            let stop_overdue = stop_since.is_some_and(|t| t.elapsed() > STOP_GRACE);
            if stop_overdue || ex.finish.load(Ordering::Acquire) {
                // Zero torque: the robot's own gravity compensation alone, then the motion ends.
                let done = franka::motion_finished(Torques::new([0.0; 7]));
                return match ctl.write_once(&done) {
                    Ok(()) if stop_overdue => Some(LinkEnd::Stopped),
                    Ok(()) => None,
                    Err(e) => Some(classify(&e)),
                };
            }
            if spins < 200 {
                std::hint::spin_loop();
                spins += 1;
            } else {
                thread::park_timeout(Duration::from_micros(200));
            }
            if waited.elapsed() > Duration::from_millis(100) {
                // The executor is gone or stuck: dropping `ctl` cancels the motion.
                return Some(LinkEnd::Link("no torque command from the executor for 100 ms".into()));
            }
        }
        if stop_since.is_none() && stop.is_some_and(StopRequest::is_requested) {
            stop_since = Some(Instant::now());
        }
        if stop_since.is_some_and(|t| t.elapsed() > STOP_GRACE) {
            let done = franka::motion_finished(Torques::new([0.0; 7]));
            return match ctl.write_once(&done) {
                Ok(()) => Some(LinkEnd::Stopped),
                Err(e) => Some(classify(&e)),
            };
        }
        let mut tau = [0.0; 7];
        for (t, s) in tau.iter_mut().zip(&ex.tau) {
            *t = f64::from_bits(s.load(Ordering::Relaxed));
        }
        // The driver's write already refused non-finite torques; this guards the wire itself.
        if tau.iter().any(|v| !v.is_finite()) {
            return Some(LinkEnd::Link("non-finite torque command refused before sending".into()));
        }
        // Rate limiting against both what this client sent last (so consecutive commands never
        // differ by more than rate x 1 ms) and what the robot reports it applied (tau_J_d, as
        // libfranka's limitRate does, so a command that arrived late is not stepped over).
        let reference = last_sent.unwrap_or(state.tau_J_d);
        if cfg.cutoff_hz < franka::MAX_CUTOFF_FREQUENCY {
            for i in 0..7 {
                if let Ok(v) = franka::low_pass_filter(0.001, tau[i], reference[i], cfg.cutoff_hz) {
                    tau[i] = v;
                }
            }
        }
        if cfg.limit_rate {
            let step = cfg.torque_rate_nm_s * 0.001;
            for i in 0..7 {
                tau[i] = tau[i].clamp(reference[i] - step, reference[i] + step);
                tau[i] = tau[i].clamp(state.tau_J_d[i] - step, state.tau_J_d[i] + step);
            }
        }
        if let Err(e) = ctl.write_once(&Torques::new(tau)) {
            return Some(classify(&e));
        }
        last_sent = Some(tau);
    }
}

/// A generalised-momentum observer of the external joint torques (De Luca et al.):
/// r = K_O (M(q) dq - p0 - sum (tau_applied + r) dt), tau_ext ~ r with first-order lag 1 / K_O,
/// mapped to the TCP by the damped pseudo-inverse of J^T. For servers that publish no external
/// wrench estimate (franka-sim sends zeros). The robot's own gravity compensation cancels g;
/// the C(q, dq)^T dq term is left out (quadratic in dq: below 0.1 Nm at insertion speeds).
pub(crate) struct Observer {
    gain: f64,
    p0: Option<nalgebra::SVector<f64, 7>>,
    integral: nalgebra::SVector<f64, 7>,
    r: nalgebra::SVector<f64, 7>,
}

impl Observer {
    pub(crate) fn new(gain: f64) -> Self {
        Self { gain, p0: None, integral: nalgebra::SVector::zeros(), r: nalgebra::SVector::zeros() }
    }

    /// One step: `mass` column-major, `applied` the torques commanded over the last `dt_s`.
    /// Returns the external wrench on the TCP in the TCP frame [N, Nm].
    fn step(
        &mut self,
        mass: &[f64; 49],
        dq: &[f64; 7],
        applied: &[f64; 7],
        dt_s: f64,
        jac: &[f64; 42],
        pose: &[f64; 16],
    ) -> [f64; 6] {
        let m = nalgebra::SMatrix::<f64, 7, 7>::from_column_slice(mass);
        let p = m * nalgebra::SVector::<f64, 7>::from_column_slice(dq);
        let p0 = *self.p0.get_or_insert(p);
        self.integral += (nalgebra::SVector::<f64, 7>::from_column_slice(applied) + self.r) * dt_s;
        self.r = (p - p0 - self.integral) * self.gain;
        let j = nalgebra::SMatrix::<f64, 6, 7>::from_column_slice(jac);
        let jjt = j * j.transpose() + nalgebra::SMatrix::<f64, 6, 6>::identity() * 1e-6;
        let w = jjt.try_inverse().map_or(nalgebra::SVector::<f64, 6>::zeros(), |inv| inv * (j * self.r));
        // Base frame to the TCP frame: R^T, with R the pose's rotation (column-major 4x4).
        let r = nalgebra::Matrix3::new(
            pose[0], pose[4], pose[8], pose[1], pose[5], pose[9], pose[2], pose[6], pose[10],
        );
        let f = r.transpose() * w.fixed_rows::<3>(0);
        let t = r.transpose() * w.fixed_rows::<3>(3);
        [f.x, f.y, f.z, t.x, t.y, t.z]
    }
}

/// Writes one state and its model into the slots (fixed-size arrays: no allocation).
fn publish(
    ex: &Exchange,
    model: &Model,
    state: &RobotState,
    observer: Option<(&mut Observer, &[f64; 7], f64)>,
) {
    ex.put(slot::TIME, &[state.time.as_secs_f64()]);
    ex.put(slot::Q, &state.q);
    ex.put(slot::DQ, &state.dq);
    ex.put(slot::TAU, &state.tau_J);
    ex.put(slot::TAU_D, &state.tau_J_d);
    ex.put(slot::RATE, &[state.control_command_success_rate]);
    // The pose from the model's forward kinematics rather than O_T_EE: on a robot the two
    // agree, and the model's is the frame its Jacobians describe; franka-sim publishes O_T_EE
    // at link 7 instead of the flange, 0.107 m short.
    let pose = model.pose(Frame::EndEffector, state);
    ex.put(slot::POSE, &pose);
    let mass = model.mass(state);
    ex.put(slot::MASS, &mass);
    ex.put(slot::CORIOLIS, &model.coriolis(state));
    // O_ddP_O is the gravity vector the robot reports (libfranka: hard-coded [0, 0, -9.81] on
    // hardware); franka-sim sends zeros, which would zero g(q): fall back to Earth's.
    let g = if state.O_ddP_O.iter().all(|v| *v == 0.0) {
        franka::model::DEFAULT_GRAVITY_EARTH
    } else {
        state.O_ddP_O
    };
    ex.put(slot::GRAVITY, &model.gravity_q(&state.q, state.m_total, &state.F_x_Ctotal, &g));
    let jac = model.zero_jacobian(Frame::EndEffector, state);
    ex.put(slot::JAC, &jac);
    ex.put(slot::JBODY, &model.body_jacobian(Frame::EndEffector, state));
    match observer {
        Some((o, applied, dt_s)) => ex.put(slot::FEXT, &o.step(&mass, &state.dq, applied, dt_s, &jac, &pose)),
        None => ex.put(slot::FEXT, &state.K_F_ext_hat_K),
    }
}

/// The robot's own stops (reflexes, limits, a preempting stop) against link failures.
fn classify(e: &FrankaError) -> LinkEnd {
    match e {
        FrankaError::Control(c) => LinkEnd::Robot(c.message.clone()),
        FrankaError::Command(m) => LinkEnd::Robot(m.clone()),
        other => LinkEnd::Link(other.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_observer_recovers_a_held_external_torque() {
        // An arm held still against an external torque: the commanded torque balances it, so the
        // observer must converge to its negative, with time constant 1 / K_O.
        let mut mass = [0.0; 49];
        for i in 0..7 {
            mass[i * 8] = 1.0;
        }
        let mut jac = [0.0; 42];
        for i in 0..6 {
            jac[i * 6 + i] = 1.0;
        }
        let mut pose = [0.0; 16];
        for i in 0..4 {
            pose[i * 5] = 1.0;
        }
        let applied = [2.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0];
        let mut o = Observer::new(50.0);
        let mut w = [0.0; 6];
        for k in 0..1000 {
            w = o.step(&mass, &[0.0; 7], &applied, 0.001, &jac, &pose);
            if k == 19 {
                // One time constant (20 ms): 1 - 1/e of the way, within the discretisation.
                assert!((w[0] + 2.0 * (1.0 - (-1.0f64).exp())).abs() < 0.05, "{w:?}");
            }
        }
        assert!((w[0] + 2.0).abs() < 1e-5 && (w[2] - 1.0).abs() < 1e-5, "{w:?}");
        assert!(w[1].abs() < 1e-9 && w[3..].iter().all(|v| v.abs() < 1e-9), "{w:?}");
    }
}
