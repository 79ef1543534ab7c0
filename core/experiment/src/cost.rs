//! The cost of a candidate: seeded trials through the one trial runner, each trial's cost summed
//! in seed order.

use crate::ExperimentError;
use std::ops::ControlFlow;
use tacdiff_core::executor::{Executor, TrialOutcome};
use tacdiff_core::plugin::Registry;
use tacdiff_core::runner::{TrialError, TrialJob, TrialSink, run_trials};
use tacdiff_core::task::LoadedTask;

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
    run_trials(&[task], &|| registry.clone(), &jobs, 1, false, &sink)?;
    let (sum, ok, failure) = sink.acc.into_inner().unwrap_or_else(|p| p.into_inner());
    if let Some(m) = failure {
        return Err(ExperimentError::Trial(m));
    }
    Ok(Evaluation { cost: sum / seeds.len().max(1) as f64, successes: ok, trials: seeds.len() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cost_orders_success_below_failure() {
        let e = [0.0, 0.0, 0.02, 0.0, 0.0, 0.0];
        assert!(trial_cost(true, 14.9, 15.0, &e, 0.02) < 1.0);
        assert!((trial_cost(false, 15.0, 15.0, &e, 0.02) - 2.0).abs() < 1e-12);
        assert!(trial_cost(false, 15.0, 15.0, &[0.0, 0.0, 0.01, 0.0, 0.0, 0.0], 0.02) < 2.0);
    }
}
