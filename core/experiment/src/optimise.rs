//! CMA-ES over the space: candidates of a generation evaluated in parallel, the first failure
//! stopping the run with its candidate named.

use crate::cost::{Evaluation, evaluate};
use crate::tree_values::{current_values, with_values};
use crate::{ExperimentError, Space};
use cmaes::{CMAESOptions, DVector, ParallelObjectiveFunction};
use std::sync::Mutex;
use tacdiff_core::plugin::Registry;
use tacdiff_core::task::LoadedTask;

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
                let named =
                    ExperimentError::Candidate { values: self.space.describe(&values), source: Box::new(e) };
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
    let pool = rayon::ThreadPoolBuilder::new().num_threads(settings.jobs.max(1)).build()?;
    let start = evaluate(task, &registry(), &seeds)?;
    let log = Mutex::new(Vec::new());
    let failure = Mutex::new(None);
    let objective = Objective { task, space, registry, seeds, log: &log, on_eval, failure: &failure };
    let mut cma = CMAESOptions::new(space.encode(&start_values), settings.sigma)
        .population_size(settings.population.max(2))
        .max_generations(settings.generations)
        .seed(settings.optimiser_seed)
        .build(objective)
        .map_err(|e| ExperimentError::Options(format!("{e:?}")))?;
    let mut best: (Vec<f64>, Evaluation) = (start_values.clone(), start.clone());
    let mut history = Vec::new();
    for g in 1..=settings.generations {
        let stop = pool.install(|| cma.next_parallel());
        if let Some(e) = failure.lock().map_err(|_| ExperimentError::Panicked)?.take() {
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
