//! The executor on the point-mass driver: policies in virtual time, safe refusal of bad
//! observations, determinism, and no allocation on the steady 1 kHz path.

#![allow(clippy::field_reassign_with_default)]

mod common;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use tacdiff_core::executor::EndReason;
use tacdiff_core::observation::PolicyInput;
use tacdiff_core::params::{Param, ParamSpec, Params};
use tacdiff_core::plugin::{PluginError, PluginSource, Registry};
use tacdiff_core::policy::{Policy, PolicyContext, PolicyFactory, PolicyOutput};
use tacdiff_core::robot::{RobotModel, RobotState};
use tacdiff_core::task::load_task;

#[global_allocator]
static GLOBAL: common::alloc_count::Counting = common::alloc_count::Counting;

use common::alloc_count::allocations;

/// A policy that pushes down with a constant force, or returns NaN, counting its calls.
struct Push {
    force: f32,
    calls: Arc<std::sync::atomic::AtomicU64>,
}

impl Policy for Push {
    fn reset(&mut self, _seed: u64) {}
    fn act(&mut self, _input: &PolicyInput) -> Result<PolicyOutput, PluginError> {
        self.calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        Ok([0.0, 0.0, self.force, 0.0, 0.0, 0.0])
    }
}

const FORCE: Param<f64> = Param::scalar("force_n", "N", 8.0, -100.0, 100.0, "push");

const PUSH_PARAMS: &[ParamSpec] = &[FORCE.spec()];

struct PushFactory(Arc<std::sync::atomic::AtomicU64>);

impl PolicyFactory for PushFactory {
    fn name(&self) -> &str {
        "push"
    }
    fn description(&self) -> &str {
        "test policy"
    }
    fn params(&self) -> &[ParamSpec] {
        PUSH_PARAMS
    }
    fn create(&self, p: &Params) -> Result<Box<dyn Policy>, PluginError> {
        Ok(Box::new(Push { force: p.get(FORCE) as f32, calls: self.0.clone() }))
    }
}

/// A policy that records the context of every call: (clock, pose z, previous pose z).
struct Probe(Arc<std::sync::Mutex<Vec<(f64, f32, f32)>>>);

impl Policy for Probe {
    fn reset(&mut self, _seed: u64) {}
    fn act(&mut self, _input: &PolicyInput) -> Result<PolicyOutput, PluginError> {
        Err(PluginError::failed("the executor calls act_at"))
    }
    fn act_at(&mut self, _input: &PolicyInput, c: &PolicyContext) -> Result<PolicyOutput, PluginError> {
        if let Ok(mut v) = self.0.lock() {
            v.push((c.clock_s, c.pose[2], c.pose_prev[2]));
        }
        Ok([0.0, 0.0, 8.0, 0.0, 0.0, 0.0])
    }
}

struct ProbeFactory(Arc<std::sync::Mutex<Vec<(f64, f32, f32)>>>);

impl PolicyFactory for ProbeFactory {
    fn name(&self) -> &str {
        "probe"
    }
    fn description(&self) -> &str {
        "test policy recording its context"
    }
    fn params(&self) -> &[ParamSpec] {
        &[]
    }
    fn create(&self, _p: &Params) -> Result<Box<dyn Policy>, PluginError> {
        Ok(Box::new(Probe(self.0.clone())))
    }
}

fn registry(calls: &Arc<std::sync::atomic::AtomicU64>) -> Registry {
    let mut r = Registry::new();
    r.add_filter(Arc::new(tacdiff_filter_ds::DynamicSystemFilterFactory), PluginSource::BuiltIn);
    r.add_filter(Arc::new(tacdiff_filter_hold::HoldFilterFactory), PluginSource::BuiltIn);
    r.add_driver(Arc::new(tacdiff_driver_point_mass::PointMassFactory), PluginSource::BuiltIn);
    r.add_policy(Arc::new(PushFactory(calls.clone())), PluginSource::BuiltIn);
    for f in tacdiff_skills::factories() {
        r.add_primitive(f, PluginSource::BuiltIn);
    }
    r
}

fn trees() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("trees")
}

fn task_file(body: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tacdiff-exec-{}-{}", std::process::id(), rand_suffix()));
    std::fs::create_dir_all(&dir).expect("dir");
    let p = dir.join("task.yaml");
    std::fs::write(&p, body).expect("write");
    p
}

fn rand_suffix() -> u64 {
    use std::hash::{BuildHasher, RandomState};
    RandomState::new().hash_one(0u8)
}

/// The true hole lies 3 mm beside the nominal one: the peg lands on the table, contact succeeds,
/// and `policy_insert` pushes (it cannot find the hole: this policy only pushes down).
fn diffusion_task(extra: &str) -> String {
    format!(
        "driver:\n  plugin: point_mass\n  params: {{hole_width_m: 0.004, hole_depth_m: 0.03, hole_offset_m: [0.003, 0.0]}}\nhole:\n  position_m: [0.5, 0.0, 0.1]\n\
         tree: {}\npolicy:\n  backend: push\n  rate_hz: 100\nsuccess:\n  depth_m: 0.02\ntime_limit_s: 3\n{extra}",
        trees().join("expert-policy-insertion.yaml").display()
    )
}

/// The diffusion task with its tree replaced by `tree_yaml` (written beside the task).
fn diffusion_task_with_tree(tree_yaml: &str) -> String {
    let dir = task_file("").parent().map(Path::to_path_buf).expect("dir");
    let tree = dir.join("tree.yaml");
    std::fs::write(&tree, tree_yaml).expect("write tree");
    diffusion_task("").replace(
        &trees().join("expert-policy-insertion.yaml").display().to_string(),
        &tree.display().to_string(),
    )
}

const POLICY_ONLY: &str = "root:\n  action: {primitive: policy_insert}\n";

#[test]
fn a_policy_at_100_hz_is_called_100_times_a_second_of_virtual_time() {
    let calls = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let mut reg = registry(&calls);
    let task = load_task(&task_file(&diffusion_task("")), &[], &mut reg).expect("task loads");
    let mut exec = task.build_executor(&reg, true).expect("builds");
    let out = exec.run_trial(3).expect("runs");
    assert_eq!(out.reason, EndReason::TimeLimit);
    // Inferences run only while policy_insert is active: count its ticks in the trace.
    let trace = exec.trace();
    let label_of = |r: &tacdiff_core::executor::TraceRow| trace.label(r).to_string();
    let policy_ticks = trace.rows.iter().filter(|r| label_of(r) == "policy_insert").count() as u64;
    assert!(policy_ticks > 1000, "policy_insert ran {policy_ticks} ticks");
    let expected = policy_ticks.div_ceil(10);
    assert!(out.inferences.abs_diff(expected) <= 1, "{} inferences for {policy_ticks} ticks", out.inferences);
    assert_eq!(calls.load(std::sync::atomic::Ordering::Relaxed), out.inferences);
    // F_df steps every 10 ticks; the filtered F_ff never jumps by more than a fraction of a step.
    let rows: Vec<_> = trace.rows.iter().filter(|r| label_of(r) == "policy_insert").collect();
    let max_jump =
        rows.windows(2).map(|w| (w[1].feed_forward[2] - w[0].feed_forward[2]).abs()).fold(0.0, f64::max);
    assert!(max_jump < 0.35 * 8.0, "F_ff jumped by {max_jump} N");
}

#[test]
fn a_policy_is_given_its_clock_and_the_pose_now_and_six_ticks_back() {
    let calls = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let seen = Arc::new(std::sync::Mutex::new(Vec::new()));
    let mut reg = registry(&calls);
    reg.add_policy(Arc::new(ProbeFactory(seen.clone())), PluginSource::BuiltIn);
    let body = diffusion_task("").replace("backend: push\n  rate_hz: 100", "backend: probe\n  rate_hz: 1000");
    let task = load_task(&task_file(&body), &[], &mut reg).expect("task loads");
    let mut exec = task.build_executor(&reg, true).expect("builds");
    exec.run_trial(3).expect("runs");
    let trace = exec.trace();
    let depths: Vec<f64> =
        trace.rows.iter().filter(|r| trace.label(r) == "policy_insert").map(|r| r.depth_m).collect();
    let seen = seen.lock().expect("lock").clone();
    assert!(seen.len() > 1000, "{} calls", seen.len());
    // At the control rate the call of tick k is in the trace's row k; the pose's z is the depth.
    for (k, (clock, z, z_prev)) in seen.iter().enumerate().take(depths.len()).skip(6) {
        assert!((clock - k as f64 * 1e-3).abs() < 1e-9, "call {k}: clock {clock}");
        assert_eq!(*z, depths[k] as f32, "call {k}");
        assert_eq!(*z_prev, depths[k - 6] as f32, "call {k}: previous pose");
    }
}

#[test]
fn a_policy_taken_on_again_starts_its_clock_at_zero() {
    let calls = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let seen = Arc::new(std::sync::Mutex::new(Vec::new()));
    let mut reg = registry(&calls);
    reg.add_policy(Arc::new(ProbeFactory(seen.clone())), PluginSource::BuiltIn);
    // Two tries: approach, contact, then the policy for 0.5 s (the hole is 3 mm off: no success).
    let tree = format!(
        "root:\n  retry:\n    attempts: 2\n    child:\n      sequence:\n        - subtree: {}\n        \
         - timeout: {{seconds: 0.5, child: {{action: {{primitive: policy_insert}}}}}}\n",
        trees().join("approach-contact.yaml").display()
    );
    let body = diffusion_task_with_tree(&tree)
        .replace("backend: push\n  rate_hz: 100", "backend: probe\n  rate_hz: 1000");
    let task = load_task(&task_file(&body), &[], &mut reg).expect("task loads");
    let mut exec = task.build_executor(&reg, true).expect("builds");
    exec.run_trial(3).expect("runs");
    let clocks: Vec<f64> = seen.lock().expect("lock").iter().map(|c| c.0).collect();
    let starts: Vec<usize> = (0..clocks.len()).filter(|&k| clocks[k] == 0.0).collect();
    assert_eq!(starts.len(), 2, "hand-overs at calls {starts:?} of {}", clocks.len());
    // Each engagement's clock counts its own ticks from zero to about the 0.5 s timeout.
    for (i, &k) in starts.iter().enumerate() {
        let end = starts.get(i + 1).copied().unwrap_or(clocks.len());
        let last = clocks[end - 1];
        assert!((0.45..0.5).contains(&last), "engagement {i} ends at clock {last}");
        assert!(clocks[k..end].windows(2).all(|w| w[1] > w[0]), "engagement {i}'s clock does not rise");
    }
}

#[test]
fn the_hold_filter_passes_the_staircase_through() {
    let calls = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let mut reg = registry(&calls);
    let task = load_task(&task_file(&diffusion_task("filter: {plugin: hold}\n")), &[], &mut reg)
        .expect("task loads");
    let mut exec = task.build_executor(&reg, true).expect("builds");
    let out = exec.run_trial(3).expect("runs");
    assert_eq!(out.reason, EndReason::TimeLimit);
    let trace = exec.trace();
    let jumps =
        trace.rows.windows(2).filter(|w| (w[1].feed_forward[2] - w[0].feed_forward[2]).abs() > 7.9).count();
    assert!(jumps >= 1, "the first F_df must arrive as a full step without the filter");
}

#[test]
fn a_non_finite_observation_is_refused_and_the_trial_ends_holding() {
    let calls = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let mut reg = registry(&calls);
    let body = diffusion_task_with_tree(POLICY_ONLY);
    let task = load_task(&task_file(&body), &[], &mut reg).expect("task loads");
    let mut exec = task.build_executor(&reg, false).expect("builds");
    let mut state = RobotState::default();
    state.external_wrench[0] = f64::NAN;
    exec.set_state(&state, &RobotModel::default());
    let err = exec.compute_tick(0.0).expect_err("refused");
    assert!(
        matches!(
            err,
            EndReason::Fault(tacdiff_core::safety::Fault::Unphysical { quantity: "measured state", .. })
        ),
        "{err}"
    );
    assert_eq!(calls.load(std::sync::atomic::Ordering::Relaxed), 0, "the policy must not see NaN");
}

#[test]
fn the_same_seed_gives_the_same_trace() {
    let run = |seed| {
        let calls = Arc::new(std::sync::atomic::AtomicU64::new(0));
        let mut reg = registry(&calls);
        let body = diffusion_task("")
            .replace("hole_offset_m: [0.003, 0.0]", "hole_offset_m: [0.0015, 0.0], perturbation_m: 0.001");
        let task = load_task(&task_file(&body), &[], &mut reg).expect("task loads");
        let mut exec = task.build_executor(&reg, true).expect("builds");
        let out = exec.run_trial(seed).expect("runs");
        (out.ticks, out.goal_error, exec.trace().rows.clone())
    };
    let (a, b, c) = (run(7), run(7), run(8));
    assert!(a == b, "same seed, different traces");
    // Seeds move the true hole, so the error against it differs.
    assert!(a.1 != c.1, "different seeds, same outcome");
}

#[test]
fn steady_ticks_do_not_allocate() {
    steady_ticks_allocate_nothing(false, None);
}

#[test]
fn steady_ticks_with_the_trace_and_the_equivalent_action_do_not_allocate() {
    steady_ticks_allocate_nothing(true, None);
}

const AMPLITUDE: [f64; 6] = [3.0, 3.0, 2.0, 0.3, 0.3, 0.1];

#[test]
fn a_disturbance_moves_the_sent_wrench_not_the_equivalent_action_and_allocates_nothing() {
    let calm = steady_ticks_allocate_nothing(true, None);
    let disturbed = steady_ticks_allocate_nothing(
        true,
        Some(tacdiff_core::executor::DisturbanceSpec { amplitude: AMPLITUDE, period_s: 0.05, skip: vec![] }),
    );
    let mut peak = [0.0f64; 6];
    for (c, d) in calm.iter().zip(&disturbed) {
        // Same state every tick, so the undisturbed command is the same: so is its label.
        assert_eq!(c.equivalent_action, d.equivalent_action, "t {}", c.time_s);
        for j in 0..6 {
            let push = d.wrench[j] - c.wrench[j];
            assert!(push.abs() <= AMPLITUDE[j] + 1e-9, "t {} axis {j}: pushed {push}", c.time_s);
            peak[j] = peak[j].max(push.abs());
        }
    }
    assert!(peak.iter().all(|p| *p > 1e-3), "the sent wrench was disturbed on every axis: {peak:?}");
}

#[test]
fn a_disturbance_skips_the_primitives_it_is_told_to() {
    let calm = steady_ticks_allocate_nothing(true, None);
    let skipped = steady_ticks_allocate_nothing(
        true,
        Some(tacdiff_core::executor::DisturbanceSpec {
            amplitude: AMPLITUDE,
            period_s: 0.05,
            skip: vec!["policy_insert".into()],
        }),
    );
    for (c, s) in calm.iter().zip(&skipped) {
        assert_eq!(c.wrench, s.wrench, "t {}", c.time_s);
    }
}

/// `equivalent`: trace on, and a_eq computed against a `policy_insert` reference every tick;
/// `disturbance`: a random wrench added to what is sent. Returns the trace.
fn steady_ticks_allocate_nothing(
    equivalent: bool,
    disturbance: Option<tacdiff_core::executor::DisturbanceSpec>,
) -> Vec<tacdiff_core::executor::TraceRow> {
    let calls = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let mut reg = registry(&calls);
    // A reactive tree with a Rhai condition over a running primitive, plus the policy and filter.
    let body = diffusion_task_with_tree(
        "root:\n  reactive_sequence:\n    - condition: \"depth() < 0.5 && force() < 1000.0\"\n    - timeout:\n        seconds: 100\n        child:\n          action: {primitive: policy_insert, params: {depth_m: 0.4}}\n",
    );
    let task = load_task(&task_file(&body), &[], &mut reg).expect("task loads");
    let mut exec = task.build_executor(&reg, equivalent).expect("builds");
    if equivalent {
        // The tree's own policy_insert as the reference: a_eq must be its feed-forward.
        let f = reg.primitive("policy_insert").expect("policy_insert");
        let mut p = Params::defaults(f.params());
        p.set("depth_m", tacdiff_core::params::ParamValue::Scalar(0.4));
        exec.set_equivalent_reference(f.create(&p).expect("reference"));
    }
    if let Some(d) = disturbance {
        exec.set_disturbance(d);
    }
    let mut state = RobotState::default();
    let mut model = RobotModel::default();
    for i in 0..6 {
        model.jacobian[(i, i)] = 1.0;
        model.body_jacobian[(i, i)] = 1.0;
    }
    state.pose = task.hole;
    exec.set_state(&state, &model);
    for k in 0..100 {
        exec.compute_tick(k as f64 * 1e-3).expect("tick");
    }
    let before = allocations();
    for k in 100..2100 {
        exec.compute_tick(k as f64 * 1e-3).expect("tick");
    }
    let per_tick = (allocations() - before) as f64 / 2000.0;
    assert_eq!(per_tick, 0.0, "{per_tick} allocations per tick");
    if equivalent {
        let rows = &exec.trace().rows;
        assert_eq!(rows.len(), 2100);
        for r in rows {
            let a = r.equivalent_action.expect("a_eq");
            for j in 0..6 {
                assert!(
                    (a[j] - r.feed_forward[j]).abs() < 1e-9,
                    "t {} axis {j}: a_eq {a:?}, F_ff {:?}",
                    r.time_s,
                    r.feed_forward
                );
            }
        }
        assert!(rows.last().is_some_and(|r| r.feed_forward[2] > 1.0), "the policy pushed");
    }
    exec.trace().rows.clone()
}

/// The point mass as if it were a real robot: `read` waits for the next 1 ms tick of a wall clock
/// and the driver says it is not simulated, so the executor runs the policy on its own thread.
struct Paced {
    inner: Box<dyn tacdiff_core::driver::RobotDriver>,
    info: tacdiff_core::driver::DriverInfo,
    next: Option<std::time::Instant>,
}

impl tacdiff_core::driver::RobotDriver for Paced {
    fn info(&self) -> &tacdiff_core::driver::DriverInfo {
        &self.info
    }
    fn start_trial(
        &mut self,
        seed: u64,
    ) -> Result<tacdiff_core::driver::TrialSetup, tacdiff_core::driver::DriverError> {
        self.next = None;
        self.inner.start_trial(seed)
    }
    fn read(
        &mut self,
        s: &mut RobotState,
        m: &mut RobotModel,
    ) -> Result<(), tacdiff_core::driver::DriverError> {
        let now = std::time::Instant::now();
        let next = *self.next.get_or_insert(now);
        while std::time::Instant::now() < next {
            std::hint::spin_loop();
        }
        self.next = Some(next + std::time::Duration::from_millis(1));
        self.inner.read(s, m)
    }
    fn write(
        &mut self,
        tau: &tacdiff_core::spatial::JointVector,
    ) -> Result<(), tacdiff_core::driver::DriverError> {
        self.inner.write(tau)
    }
}

#[test]
fn on_a_real_time_driver_the_policy_runs_on_its_own_thread() {
    let calls = Arc::new(std::sync::atomic::AtomicU64::new(0));
    use tacdiff_core::filter::FilterFactory;
    let filter = tacdiff_filter_ds::DynamicSystemFilterFactory
        .create(&tacdiff_core::params::Params::defaults(
            tacdiff_filter_ds::DynamicSystemFilterFactory.params(),
        ))
        .expect("filter");
    let mut exec = realtime_executor(&calls, filter, &[], 0.3);
    let started = std::time::Instant::now();
    let out = exec.run_trial(0).expect("runs");
    let wall = started.elapsed().as_secs_f64();
    assert_eq!(out.ticks, 300);
    assert!(wall >= 0.29, "the driver paces the loop: {wall} s for 300 ticks");
    // The thread ran the policy many times, and its output reached the feed-forward.
    assert!(calls.load(std::sync::atomic::Ordering::Relaxed) > 10);
    let last = exec.trace().rows.last().map(|r| r.feed_forward[2]).unwrap_or(0.0);
    assert!((last - 8.0).abs() < 0.1, "F_ff settled at {last}");
    // And the executor got the policy back after the trial.
    let again = exec.run_trial(1).expect("runs again");
    assert_eq!(again.ticks, 300);
}

/// An executor on the paced (real-time) point mass, built by hand like a real robot's.
fn realtime_executor(
    calls: &Arc<std::sync::atomic::AtomicU64>,
    filter: Box<dyn tacdiff_core::filter::Filter>,
    faults: &[tacdiff_core::safety::inject::FaultSpec],
    time_limit_s: f64,
) -> tacdiff_core::executor::Executor {
    use tacdiff_core::driver::DriverFactory;
    use tacdiff_core::safety::inject::{Plugins, inject};
    let mut reg = registry(calls);
    let body = diffusion_task_with_tree(POLICY_ONLY);
    let task = load_task(&task_file(&body), &[], &mut reg).expect("task loads");
    let ctx = tacdiff_core::driver::DriverContext { object_file: None, hole: task.hole, seed: 0 };
    let inner =
        tacdiff_driver_point_mass::PointMassFactory.create(&task.driver_params, &ctx).expect("driver");
    let mut info = inner.info().clone();
    info.simulated = false;
    let driver = Box::new(Paced { inner, info, next: None });
    let policy = reg.policy("push").expect("push").create(task.policy_params.as_ref().expect("params")).ok();
    let Plugins { driver, filter, policy } = inject(faults, Plugins { driver, filter, policy });
    let signals = Arc::new(tacdiff_core::script::Signals::default());
    let engine = tacdiff_core::script::ScriptEngine::new(signals.clone(), Default::default());
    let tree = tacdiff_core::tree::TreeRuntime::build(task.tree.clone(), &reg, &engine).expect("tree");
    let config = tacdiff_core::executor::ExecutorConfig {
        time_limit_s,
        hole: task.hole,
        success: task.spec.success.clone(),
        policy_timing: tacdiff_core::executor::PolicyTiming::Measured,
        record_trace: true,
        budget_ns: 1_000_000,
        // The point mass pushed by 8 N with nothing below it speeds past 0.5 m/s.
        safety: tacdiff_core::safety::SafetyLimits { tcp_speed_m_s: 1.7, ..Default::default() },
    };
    tacdiff_core::executor::Executor::new(driver, tree, filter, policy, None, signals, config)
}

#[test]
fn in_real_time_a_policy_that_stops_answering_trips_the_action_age_limit() {
    use tacdiff_core::safety::inject::{FaultKind, FaultSpec};
    let stall =
        FaultSpec { kind: FaultKind::PolicyStall, at_s: 0.1, duration_s: None, wrench: None, factor: None };
    let filter = Box::new(tacdiff_filter_hold::HoldFilter);
    let calls = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let mut exec = realtime_executor(&calls, filter, &[stall], 2.0);
    let out = exec.run_trial(0).expect("runs");
    match &out.reason {
        EndReason::Fault(tacdiff_core::safety::Fault::ActionStale { age_s }) => {
            assert!(*age_s > 0.2 && *age_s < 0.25, "age {age_s}")
        }
        r => panic!("ended with {r}"),
    }
    // Stopped about 0.2 s after the last action (plus the 50 ms stop), long before the limit.
    assert!(out.time_s < 0.5, "ran {} s", out.time_s);
}

#[test]
fn a_stop_requested_from_another_thread_ends_the_trial_through_the_defined_stop() {
    let filter = Box::new(tacdiff_filter_hold::HoldFilter);
    let calls = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let mut exec = realtime_executor(&calls, filter, &[], 5.0);
    let stop = tacdiff_core::stop::StopRequest::new();
    exec.set_stop_request(stop.clone());
    let asker = std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_millis(200));
        stop.request();
    });
    let out = exec.run_trial(0).expect("runs");
    asker.join().expect("asker");
    assert_eq!(out.reason, EndReason::Fault(tacdiff_core::safety::Fault::StopRequested), "{}", out.reason);
    // Asked 0.2 s of wall time into a 5 s trial (the paced clock lags it on a loaded machine);
    // ended after the 50 ms stop, long before the limit.
    assert!(out.time_s > 0.05 && out.time_s < 1.0, "ended at {} s", out.time_s);
    let rows = &exec.trace().rows;
    let stopping = rows.iter().filter(|r| r.phase == "stop").count();
    assert!((45..=55).contains(&stopping), "{stopping} ticks of the defined stop");
    assert_eq!(rows.last().map(|r| r.phase), Some("stop"));
}

/// A filter that spends `ms` of wall time per step on the 1 kHz thread.
struct SlowFilter(u64);

impl tacdiff_core::filter::Filter for SlowFilter {
    fn reset(&mut self, _: &tacdiff_core::spatial::Wrench) {}
    fn step(
        &mut self,
        t: &tacdiff_core::spatial::Wrench,
    ) -> Result<tacdiff_core::spatial::Wrench, PluginError> {
        let t0 = std::time::Instant::now();
        while t0.elapsed() < std::time::Duration::from_millis(self.0) {
            std::hint::spin_loop();
        }
        Ok(*t)
    }
}

#[test]
fn in_real_time_overruns_in_a_row_stop_the_task() {
    let calls = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let mut exec = realtime_executor(&calls, Box::new(SlowFilter(2)), &[], 2.0);
    let out = exec.run_trial(0).expect("runs");
    assert_eq!(
        out.reason,
        EndReason::Fault(tacdiff_core::safety::Fault::Overruns { in_a_row: 10 }),
        "{}",
        out.reason
    );
    assert!(out.ticks < 100, "{} ticks", out.ticks);
}
