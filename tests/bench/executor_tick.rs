//! One executor tick without the driver: observation (with F_in), tree (bonsai + halting, a Rhai
//! condition), feed-forward (filter), control law (with Lambda) and limits.
//!
//! `cargo bench --bench executor_tick` prints criterion's estimate and, from a histogram of
//! 200,000 individually timed ticks, the median and p99.
#![allow(clippy::field_reassign_with_default)]

use criterion::Criterion;
use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;
use tacdiff_core::executor::Executor;
use tacdiff_core::nalgebra::{Translation3, UnitQuaternion, Vector3};
use tacdiff_core::observation::PolicyInput;
use tacdiff_core::params::{ParamSpec, Params};
use tacdiff_core::plugin::{PluginError, PluginSource, Registry};
use tacdiff_core::policy::{Policy, PolicyFactory, PolicyOutput};
use tacdiff_core::robot::{RobotModel, RobotState};
use tacdiff_core::spatial::{Jacobian, JointMatrix, Pose};
use tacdiff_core::task::load_task;
use tacdiff_core::timing::TickTimer;

struct Constant;
impl Policy for Constant {
    fn reset(&mut self, _: u64) {}
    fn act(&mut self, x: &PolicyInput) -> Result<PolicyOutput, PluginError> {
        Ok([0.0, 0.0, 5.0 + 1e-3 * x[0], 0.0, 0.0, 0.0])
    }
}
struct ConstantFactory;
impl PolicyFactory for ConstantFactory {
    fn name(&self) -> &str {
        "constant"
    }
    fn description(&self) -> &str {
        "bench policy"
    }
    fn params(&self) -> &[ParamSpec] {
        &[]
    }
    fn create(&self, _: &Params) -> Result<Box<dyn Policy>, PluginError> {
        Ok(Box::new(Constant))
    }
}

fn registry() -> Registry {
    let mut r = Registry::new();
    r.add_filter(Arc::new(tacdiff_filter_ds::DynamicSystemFilterFactory), PluginSource::BuiltIn);
    r.add_driver(Arc::new(tacdiff_driver_point_mass::PointMassFactory), PluginSource::BuiltIn);
    r.add_policy(Arc::new(ConstantFactory), PluginSource::BuiltIn);
    for f in tacdiff_skills::factories() {
        r.add_primitive(f, PluginSource::BuiltIn);
    }
    r
}

/// A Panda-sized state and model: full, well-conditioned matrices.
fn state_and_model() -> (RobotState, RobotModel) {
    let mut state = RobotState::default();
    state.pose = Pose::from_parts(
        Translation3::new(0.5, 0.01, 0.12),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 3.1),
    );
    state.twist = tacdiff_core::spatial::Twist::new(0.001, -0.002, 0.01, 0.01, 0.0, -0.02);
    state.external_wrench = tacdiff_core::spatial::Wrench::new(0.5, -0.3, -4.0, 0.01, 0.02, 0.0);
    state.tau_measured = tacdiff_core::spatial::JointVector::from_fn(|i, _| 0.3 * i as f64 - 1.0);
    let a = JointMatrix::from_fn(|r, c| ((r * 7 + c) as f64 * 0.7).sin() * 0.3);
    let model = RobotModel {
        mass: a * a.transpose() + JointMatrix::identity() * 0.5,
        coriolis: tacdiff_core::spatial::JointVector::from_fn(|i, _| 0.01 * i as f64),
        gravity: tacdiff_core::spatial::JointVector::from_fn(|i, _| if i < 4 { 5.0 } else { 0.5 }),
        jacobian: Jacobian::from_fn(|r, c| {
            ((r * 7 + c) as f64 * 0.37).cos() * 0.4 + if r == c { 0.5 } else { 0.0 }
        }),
        body_jacobian: Jacobian::from_fn(|r, c| {
            ((r * 7 + c) as f64 * 0.53).sin() * 0.4 + if r == c { 0.5 } else { 0.0 }
        }),
    };
    (state, model)
}

fn executor(tree: &str, policy: bool) -> Executor {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("tacdiff-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let tree_path = dir.join(format!("tree-{policy}.yaml"));
    std::fs::write(&tree_path, tree).expect("tree");
    let policy = if policy { "policy:\n  backend: constant\n  rate_hz: 141.8\n" } else { "" };
    let task = format!(
        "driver: {{plugin: point_mass}}\nhole: {{position_m: [0.5, 0.0, 0.1]}}\ntree: {}\n{policy}success: {{depth_m: 0.5}}\ntime_limit_s: 600\n",
        tree_path.display()
    );
    let task_path = dir.join(format!("task-{}.yaml", policy.len()));
    std::fs::write(&task_path, task).expect("task");
    let _ = root;
    let mut reg = registry();
    let t = load_task(&task_path, &[], &mut reg).expect("task loads");
    let mut exec = t.build_executor(&reg, false).expect("executor");
    let (s, m) = state_and_model();
    exec.set_state(&s, &m);
    exec
}

const EXPERT: &str = "root:\n  reactive_sequence:\n    - condition: \"depth() < 0.4 && force() < 100.0\"\n    - timeout:\n        seconds: 900\n        child:\n          action: {primitive: wiggle, params: {push_n: 8}}\n";
const DIFFUSION: &str = "root:\n  reactive_sequence:\n    - condition: \"depth() < 0.4\"\n    - action: {primitive: policy_insert, params: {depth_m: 0.4}}\n";

fn histogram(exec: &mut Executor, n: usize) -> TickTimer {
    let mut t = TickTimer::new(20_000);
    for k in 0..n {
        let t0 = Instant::now();
        let tau = exec.compute_tick(k as f64 * 1e-3).expect("tick");
        black_box(tau);
        t.record(t0.elapsed().as_nanos() as u64);
    }
    t
}

fn main() {
    let mut c = Criterion::default().configure_from_args().sample_size(50);
    for (name, tree, policy) in
        [("expert wiggle tree", EXPERT, false), ("diffusion tree + ds filter", DIFFUSION, true)]
    {
        let mut exec = executor(tree, policy);
        let mut k = 0u64;
        c.bench_function(&format!("executor tick: {name}"), |b| {
            b.iter(|| {
                k += 1;
                black_box(exec.compute_tick(k as f64 * 1e-3).expect("tick"))
            })
        });
        let mut exec = executor(tree, policy);
        let h = histogram(&mut exec, 200_000);
        println!(
            "executor tick ({name}), 200000 ticks timed one by one: median {} ns, p99 {} ns, max {} ns, {} over 20 us",
            h.quantile_ns(0.5),
            h.quantile_ns(0.99),
            h.max_ns(),
            h.overruns()
        );
    }
    c.final_summary();
}
