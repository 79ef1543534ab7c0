//! Black-box optimisation of an expert skill's parameters (the reference's BBO over the 18
//! wiggle parameters), by CMA-ES (crate `cmaes`) over seeded simulated trials.
//!
//! A [`Space`] names the parameters of one primitive of the task's tree (by primitive name) and
//! their ranges; a candidate is a point of the unit cube mapped linearly onto those ranges (values
//! outside are clamped). Its cost is the mean over `seeds` trials of `time / time_limit` for a
//! success and `1 + pose error` for a failure, the pose error being the final distance to the goal
//! divided by the success depth, at most 1 (so every failure costs 1 to 2 and every success less
//! than 1). Candidates of a generation are evaluated in parallel on `jobs` threads.

use cmaes::{CMAESOptions, DVector, ParallelObjectiveFunction};
use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::sync::Mutex;
use tacdiff_core::executor::{Executor, TrialOutcome};
use tacdiff_core::params::{Param, ParamValue};
use tacdiff_core::plugin::Registry;
use tacdiff_core::runner::{TrialError, TrialJob, TrialSink, run_trials};
use tacdiff_core::task::LoadedTask;
use tacdiff_core::tree::load::NodeKind;

/// One optimised value: `param[indices]` of the primitive (several indices are tied together).
#[derive(Clone, Debug, PartialEq)]
pub struct Dimension {
    /// Parameter name of the primitive.
    pub param: String,
    /// Indices into a vector parameter that take the value (empty for a scalar).
    pub indices: Vec<usize>,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Short label for reports.
    pub label: String,
}

impl Dimension {
    /// A scalar parameter of the primitive, by its declared constant.
    pub fn scalar(param: Param<f64>, lo: f64, hi: f64, label: &str) -> Self {
        Self { param: param.name().into(), indices: Vec::new(), lo, hi, label: label.into() }
    }

    /// Entries `indices` of a vector parameter (tied together), by its declared constant; an
    /// index beyond `N` is refused where the values are read ([`current_values`]).
    pub fn entries<const N: usize>(
        param: Param<[f64; N]>,
        indices: &[usize],
        lo: f64,
        hi: f64,
        label: &str,
    ) -> Self {
        Self { param: param.name().into(), indices: indices.to_vec(), lo, hi, label: label.into() }
    }
}

/// What is optimised.
#[derive(Clone, Debug, PartialEq)]
pub struct Space {
    /// The primitive whose first occurrence in the tree gets the values.
    pub primitive: String,
    /// The dimensions.
    pub dims: Vec<Dimension>,
}

impl Space {
    /// `label = value` for each dimension, for error messages.
    pub fn describe(&self, values: &[f64]) -> String {
        let parts: Vec<String> =
            self.dims.iter().zip(values).map(|(d, v)| format!("{} = {}", d.label, round(*v))).collect();
        format!("{{{}}}", parts.join(", "))
    }

    /// The reference's 18 parameters on the `expert_insert` primitive: 6 search amplitudes,
    /// 5 frequencies (x, y, z, rx, ry; rz keeps the tree's), 5 phases (y, z, rx, ry, rz,
    /// relative to x, which keeps the tree's), 2 stiffnesses (lateral x = y, rotational).
    pub fn expert18() -> Self {
        use tacdiff_skills::expert_insert::{
            NAME, SEARCH_AMPLITUDE as A, SEARCH_FREQUENCY as F, SEARCH_PHASE as P, SEARCH_STIFFNESS as K,
        };
        let tau = std::f64::consts::TAU;
        Self {
            primitive: NAME.into(),
            dims: vec![
                Dimension::entries(A, &[0], 0.0, 10.0, "a_fx"),
                Dimension::entries(A, &[1], 0.0, 10.0, "a_fy"),
                Dimension::entries(A, &[2], 0.0, 10.0, "a_fz"),
                Dimension::entries(A, &[3], 0.0, 1.0, "a_tx"),
                Dimension::entries(A, &[4], 0.0, 1.0, "a_ty"),
                Dimension::entries(A, &[5], 0.0, 1.0, "a_tz"),
                Dimension::entries(F, &[0], 0.0, 3.0, "f_x"),
                Dimension::entries(F, &[1], 0.0, 3.0, "f_y"),
                Dimension::entries(F, &[2], 0.0, 3.0, "f_z"),
                Dimension::entries(F, &[3], 0.0, 3.0, "f_rx"),
                Dimension::entries(F, &[4], 0.0, 3.0, "f_ry"),
                Dimension::entries(P, &[1], 0.0, tau, "phi_y"),
                Dimension::entries(P, &[2], 0.0, tau, "phi_z"),
                Dimension::entries(P, &[3], 0.0, tau, "phi_rx"),
                Dimension::entries(P, &[4], 0.0, tau, "phi_ry"),
                Dimension::entries(P, &[5], 0.0, tau, "phi_rz"),
                Dimension::entries(K, &[0, 1], 100.0, 3000.0, "k_lat"),
                Dimension::entries(K, &[3, 4, 5], 2.0, 200.0, "k_rot"),
            ],
        }
    }

    /// The shipped expert's parameters on the `corner_insert` primitive (cost is dominated by
    /// the fixed stage durations on success, by the forces and the tilt on failure): the four
    /// stage durations, the tilt and shift, the pushes and lateral forces, and the wiggle
    /// (yaw search) amplitude and frequency.
    pub fn corner12() -> Self {
        use tacdiff_skills::corner_insert as c;
        Self {
            primitive: c::NAME.into(),
            dims: vec![
                Dimension::scalar(c::TILT_TIME, 0.2, 1.2, "t_tilt"),
                Dimension::scalar(c::DROP_TIME, 0.05, 0.6, "t_drop"),
                Dimension::scalar(c::SLIDE_TIME, 0.3, 2.5, "t_slide"),
                Dimension::scalar(c::STAND_TIME, 0.3, 2.5, "t_stand"),
                Dimension::scalar(c::TILT, 0.05, 0.3, "tilt"),
                Dimension::scalar(c::OFFSET, 0.0, 0.006, "offset"),
                Dimension::scalar(c::PUSH, 2.0, 20.0, "push"),
                Dimension::scalar(c::SLIDE_PUSH, 1.0, 10.0, "slide_push"),
                Dimension::scalar(c::CORNER_FORCE, 1.0, 10.0, "f_corner"),
                Dimension::scalar(c::INSERT_CORNER_FORCE, 0.0, 5.0, "f_corner_in"),
                Dimension::scalar(c::YAW_TORQUE, 0.0, 0.3, "a_tz"),
                Dimension::scalar(c::YAW_FREQUENCY, 0.2, 4.0, "f_tz"),
            ],
        }
    }

    /// The space for a task's tree: [`Space::expert18`] when it has an `expert_insert` action,
    /// else [`Space::corner12`] when it has a `corner_insert` one (the shipped expert).
    pub fn for_task(task: &LoadedTask) -> Result<Self, ExperimentError> {
        for space in [Self::expert18(), Self::corner12()] {
            if target_node(task, &space.primitive).is_ok() {
                return Ok(space);
            }
        }
        Err(err("the task's tree has no `expert_insert` or `corner_insert` action to optimise"))
    }

    /// The values of a unit-cube point, clamped to the ranges.
    pub fn decode(&self, x: &[f64]) -> Vec<f64> {
        self.dims.iter().zip(x).map(|(d, u)| d.lo + u.clamp(0.0, 1.0) * (d.hi - d.lo)).collect()
    }

    /// The unit-cube point of values.
    pub fn encode(&self, v: &[f64]) -> Vec<f64> {
        self.dims.iter().zip(v).map(|(d, x)| ((x - d.lo) / (d.hi - d.lo)).clamp(0.0, 1.0)).collect()
    }
}

/// Errors of the optimiser.
#[derive(Debug)]
pub struct ExperimentError(pub String);

impl std::fmt::Display for ExperimentError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ExperimentError {}

fn err(m: impl Into<String>) -> ExperimentError {
    ExperimentError(m.into())
}

/// Index of the first action node running `primitive`.
fn target_node(task: &LoadedTask, primitive: &str) -> Result<usize, ExperimentError> {
    task.tree
        .nodes
        .iter()
        .position(|n| matches!(&n.kind, NodeKind::Action { primitive: p, .. } if p == primitive))
        .ok_or_else(|| err(format!("the task's tree has no `{primitive}` action to optimise")))
}

/// Current values of the space's dimensions in the task's tree (the optimiser's start).
pub fn current_values(task: &LoadedTask, space: &Space) -> Result<Vec<f64>, ExperimentError> {
    let node = target_node(task, &space.primitive)?;
    let NodeKind::Action { params, .. } = &task.tree.nodes[node].kind else {
        return Err(err("not an action"));
    };
    let map: BTreeMap<&String, &ParamValue> = params.iter().collect();
    space
        .dims
        .iter()
        .map(|d| {
            let v = map
                .get(&d.param)
                .ok_or_else(|| err(format!("`{}` has no parameter `{}`", space.primitive, d.param)))?;
            match (v, d.indices.first()) {
                (ParamValue::Scalar(x), None) => Ok(*x),
                (ParamValue::Vector(xs), Some(&i)) => {
                    xs.get(i).copied().ok_or_else(|| err(format!("`{}` has no index {i}", d.param)))
                }
                _ => Err(err(format!("`{}`: scalar/vector mismatch", d.param))),
            }
        })
        .collect()
}

/// A copy of `task` with the space's values set in its tree.
pub fn with_values(task: &LoadedTask, space: &Space, values: &[f64]) -> Result<LoadedTask, ExperimentError> {
    let mut t = task.clone();
    let node = target_node(&t, &space.primitive)?;
    let NodeKind::Action { params, .. } = &mut t.tree.nodes[node].kind else {
        return Err(err("not an action"));
    };
    let mut map: BTreeMap<String, ParamValue> = params.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
    for (d, &x) in space.dims.iter().zip(values) {
        let entry = map.get_mut(&d.param).ok_or_else(|| err(format!("no parameter `{}`", d.param)))?;
        match entry {
            ParamValue::Scalar(s) => *s = x,
            ParamValue::Vector(v) => {
                for &i in &d.indices {
                    if let Some(e) = v.get_mut(i) {
                        *e = x;
                    }
                }
            }
            _ => return Err(err(format!("`{}` is not numeric", d.param))),
        }
    }
    *params = tacdiff_core::params::Params::from_map(map);
    Ok(t)
}

/// Result of one candidate.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// Mean cost.
    pub cost: f64,
    /// Successes among the seeds.
    pub successes: usize,
    /// Trials run.
    pub trials: usize,
}

/// Cost of one trial (see the crate docs).
pub fn trial_cost(success: bool, time_s: f64, time_limit_s: f64, goal_error: &[f64; 6], depth_m: f64) -> f64 {
    if success {
        time_s / time_limit_s
    } else {
        let e = (goal_error[0].powi(2) + goal_error[1].powi(2) + goal_error[2].powi(2)).sqrt();
        1.0 + (e / depth_m.max(1e-6)).min(1.0)
    }
}

/// Sums the costs of a candidate's trials as the runner hands them over.
struct CostSink<'a> {
    task: &'a LoadedTask,
    acc: std::sync::Mutex<(f64, usize, Option<String>)>,
}

impl TrialSink for CostSink<'_> {
    fn finished(&self, _job: usize, o: TrialOutcome, _exec: &Executor) -> ControlFlow<()> {
        let spec = &self.task.spec;
        let c = trial_cost(o.success, o.time_s, spec.time_limit_s, &o.goal_error, spec.success.depth_m);
        let mut acc = self.acc.lock().unwrap_or_else(|p| p.into_inner());
        acc.0 += c;
        acc.1 += usize::from(o.success);
        ControlFlow::Continue(())
    }

    fn failed(&self, e: TrialError) -> ControlFlow<()> {
        self.acc.lock().unwrap_or_else(|p| p.into_inner()).2.get_or_insert(e.message);
        ControlFlow::Break(())
    }
}

/// Runs `seeds` trials of `task` and returns the mean cost, through the one trial runner
/// ([`tacdiff_core::runner`]) on one worker: candidates run in parallel, a candidate's trials in
/// seed order, so its cost is summed in the same order every time.
pub fn evaluate(
    task: &LoadedTask,
    registry: &Registry,
    seeds: &[u64],
) -> Result<Evaluation, ExperimentError> {
    let sink = CostSink { task, acc: std::sync::Mutex::new((0.0, 0, None)) };
    let jobs: Vec<TrialJob> = seeds.iter().map(|&s| TrialJob::plain(0, s)).collect();
    run_trials(&[task], &|| registry.clone(), &jobs, 1, false, &sink).map_err(|e| err(e.to_string()))?;
    let (sum, ok, failure) = sink.acc.into_inner().unwrap_or_else(|p| p.into_inner());
    if let Some(m) = failure {
        return Err(err(m));
    }
    Ok(Evaluation { cost: sum / seeds.len().max(1) as f64, successes: ok, trials: seeds.len() })
}

/// Optimiser settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Generations (CMA-ES updates).
    pub generations: usize,
    /// Candidates per generation.
    pub population: usize,
    /// Seeded trials per candidate (seeds base..base + n).
    pub seeds: usize,
    /// Base seed of the trials.
    pub base_seed: u64,
    /// Worker threads.
    pub jobs: usize,
    /// Initial step size in the unit cube.
    pub sigma: f64,
    /// Seed of the optimiser's own sampling.
    pub optimiser_seed: u64,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            generations: 20,
            population: 12,
            seeds: 4,
            base_seed: 1000,
            jobs: 2,
            sigma: 0.15,
            optimiser_seed: 1,
        }
    }
}

/// Progress after each generation.
#[derive(Clone, Debug, PartialEq)]
pub struct Progress {
    /// Generation just finished (1-based).
    pub generation: usize,
    /// Best mean cost so far.
    pub best_cost: f64,
    /// Its successes / trials.
    pub best_successes: usize,
    /// Trials per candidate.
    pub trials: usize,
    /// Mean cost of this generation's candidates.
    pub generation_mean: f64,
}

/// The best candidate found.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// Parameter values (in the space's order).
    pub values: Vec<f64>,
    /// Its evaluation.
    pub evaluation: Evaluation,
    /// Evaluation of the starting point.
    pub start: Evaluation,
    /// Per-generation progress.
    pub history: Vec<Progress>,
}

struct Objective<'a> {
    task: &'a LoadedTask,
    space: &'a Space,
    registry: &'a (dyn Fn() -> Registry + Sync),
    seeds: Vec<u64>,
    log: &'a Mutex<Vec<(Vec<f64>, Evaluation)>>,
    on_eval: &'a (dyn Fn() + Sync),
    /// The first evaluation that failed: it stops the optimisation after this generation.
    failure: &'a Mutex<Option<ExperimentError>>,
}

impl ParallelObjectiveFunction for Objective<'_> {
    fn evaluate_parallel(&self, x: &DVector<f64>) -> f64 {
        let values = self.space.decode(x.as_slice());
        let failed = match self.failure.lock() {
            Ok(f) => f.is_some(),
            Err(_) => true,
        };
        if failed {
            // Already failed: the generation is thrown away, its costs unused.
            return f64::MAX;
        }
        let e = match with_values(self.task, self.space, &values)
            .and_then(|t| evaluate(&t, &(self.registry)(), &self.seeds))
        {
            Ok(e) => e,
            Err(e) => {
                let named = err(format!("evaluating the candidate {}: {e}", self.space.describe(&values)));
                if let Ok(mut f) = self.failure.lock() {
                    f.get_or_insert(named);
                }
                return f64::MAX;
            }
        };
        // Out-of-range points cost a little more, so the search returns into the box.
        let out: f64 = x.iter().map(|u| (u - u.clamp(0.0, 1.0)).abs()).sum();
        let cost = e.cost + 0.1 * out;
        if let Ok(mut l) = self.log.lock() {
            l.push((values, e));
        }
        (self.on_eval)();
        cost
    }
}

/// Runs CMA-ES from the task's current values. `registry` builds a registry per evaluation (the
/// executor's plugins); `progress` is called after each generation, `on_eval` after each
/// candidate.
pub fn optimise(
    task: &LoadedTask,
    space: &Space,
    settings: &Settings,
    registry: &(dyn Fn() -> Registry + Sync),
    on_eval: &(dyn Fn() + Sync),
    progress: &mut dyn FnMut(&Progress),
) -> Result<Outcome, ExperimentError> {
    let start_values = current_values(task, space)?;
    let seeds: Vec<u64> = (0..settings.seeds as u64).map(|k| settings.base_seed + k).collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(settings.jobs.max(1))
        .build()
        .map_err(|e| err(e.to_string()))?;
    let start = evaluate(task, &registry(), &seeds)?;
    let log = Mutex::new(Vec::new());
    let failure = Mutex::new(None);
    let objective = Objective { task, space, registry, seeds, log: &log, on_eval, failure: &failure };
    let mut cma = CMAESOptions::new(space.encode(&start_values), settings.sigma)
        .population_size(settings.population.max(2))
        .max_generations(settings.generations)
        .seed(settings.optimiser_seed)
        .build(objective)
        .map_err(|e| err(format!("CMA-ES options: {e:?}")))?;
    let mut best: (Vec<f64>, Evaluation) = (start_values.clone(), start.clone());
    let mut history = Vec::new();
    for g in 1..=settings.generations {
        let stop = pool.install(|| cma.next_parallel());
        if let Some(e) = failure.lock().map_err(|_| err("an evaluation panicked"))?.take() {
            return Err(e);
        }
        let log: Vec<(Vec<f64>, Evaluation)> =
            log.lock().map(|mut l| std::mem::take(&mut *l)).unwrap_or_default();
        let mean = log.iter().map(|(_, e)| e.cost).sum::<f64>() / log.len().max(1) as f64;
        for (v, e) in log {
            if e.cost < best.1.cost {
                best = (v, e);
            }
        }
        let p = Progress {
            generation: g,
            best_cost: best.1.cost,
            best_successes: best.1.successes,
            trials: best.1.trials,
            generation_mean: mean,
        };
        progress(&p);
        history.push(p);
        if stop.is_some() {
            break;
        }
    }
    Ok(Outcome { values: best.0, evaluation: best.1, start, history })
}

/// The best values as a YAML mapping of the primitive's parameters (vectors in full, from the
/// task's tree with the values set), for pasting into a tree file.
pub fn values_yaml(task: &LoadedTask, space: &Space, values: &[f64]) -> Result<String, ExperimentError> {
    let t = with_values(task, space, values)?;
    let node = target_node(&t, &space.primitive)?;
    let NodeKind::Action { params, .. } = &t.tree.nodes[node].kind else {
        return Err(err("not an action"));
    };
    let touched: std::collections::BTreeSet<&str> = space.dims.iter().map(|d| d.param.as_str()).collect();
    let mut out = serde_yaml::Mapping::new();
    for (k, v) in params.iter() {
        if touched.contains(k.as_str()) {
            let val = match v {
                ParamValue::Scalar(x) => serde_yaml::Value::from(round(*x)),
                ParamValue::Vector(xs) => serde_yaml::Value::Sequence(
                    xs.iter().map(|x| serde_yaml::Value::from(round(*x))).collect(),
                ),
                _ => continue,
            };
            out.insert(serde_yaml::Value::from(k.as_str()), val);
        }
    }
    serde_yaml::to_string(&out).map_err(|e| err(e.to_string()))
}

fn round(x: f64) -> f64 {
    (x * 1e4).round() / 1e4
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encode_decode_round_trip_and_clamp() {
        let s = Space::expert18();
        assert_eq!(s.dims.len(), 18);
        let v: Vec<f64> = s.dims.iter().map(|d| 0.25 * d.lo + 0.75 * d.hi).collect();
        let back = s.decode(&s.encode(&v));
        for (a, b) in v.iter().zip(&back) {
            assert!((a - b).abs() < 1e-9);
        }
        let out = s.decode(&[2.0; 18]);
        assert_eq!(out[0], s.dims[0].hi);
    }

    #[test]
    fn the_corner_space_is_scalar_and_round_trips() {
        let s = Space::corner12();
        assert!(s.dims.iter().all(|d| d.indices.is_empty() && d.lo < d.hi));
        let v: Vec<f64> = s.dims.iter().map(|d| 0.5 * (d.lo + d.hi)).collect();
        for (a, b) in s.decode(&s.encode(&v)).iter().zip(&v) {
            assert!((a - b).abs() < 1e-12);
        }
    }

    #[test]
    fn cost_orders_success_below_failure() {
        let e = [0.0, 0.0, 0.02, 0.0, 0.0, 0.0];
        assert!(trial_cost(true, 14.9, 15.0, &e, 0.02) < 1.0);
        assert!((trial_cost(false, 15.0, 15.0, &e, 0.02) - 2.0).abs() < 1e-12);
        assert!(trial_cost(false, 15.0, 15.0, &[0.0, 0.0, 0.01, 0.0, 0.0, 0.0], 0.02) < 2.0);
    }
}
