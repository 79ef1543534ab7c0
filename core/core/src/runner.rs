//! The one trial runner: trials of one or more loaded tasks on worker threads, each worker with
//! its own executor built from one registry shared by all (made once per run), every finished
//! trial handed to a sink as it ends.
//!
//! `tacdiff run` and `tacdiff experiment` both go through [`run_trials`], so they count, seed and
//! report trials the same way: trial `k` of a task runs the world from `seed` and the policy
//! from `policy_seed` ([`Executor::run_trial_seeded`]).

use crate::error::{Chain, PluginError};
use crate::executor::{Executor, TrialOutcome};
use crate::plugin::Registry;
use crate::task::LoadedTask;
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// One trial to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TrialJob {
    /// Index into the tasks given to [`run_trials`].
    pub task: usize,
    /// Seed of the world (the hole perturbation).
    pub seed: u64,
    /// Seed of the policy's sampling noise (equal to `seed` for `tacdiff run`).
    pub policy_seed: u64,
}

impl TrialJob {
    /// A trial whose policy is seeded like its world, as `tacdiff run` does.
    pub fn plain(task: usize, seed: u64) -> Self {
        Self { task, seed, policy_seed: seed }
    }
}

/// A trial that could not be run: its driver could not start it.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialError {
    /// Index of the job.
    pub job: usize,
    /// Its world seed.
    pub seed: u64,
    /// What went wrong.
    pub message: String,
}

/// Receives the trials as they end, on the worker thread that ran them (in any order).
pub trait TrialSink: Sync {
    /// Called once for each executor a worker builds, before its first trial (to attach what
    /// the task file does not say, such as `collect`'s equivalent-action reference). An error
    /// stops the run.
    fn prepare(&self, _exec: &mut Executor, _registry: &Registry) -> Result<(), PluginError> {
        Ok(())
    }
    /// Trial `job` (an index into the jobs) ended. `exec` is the executor that ran it (its trace,
    /// when recorded, is the trial's). `Break` stops the run after the trials in progress.
    fn finished(&self, job: usize, outcome: TrialOutcome, exec: &Executor) -> ControlFlow<()>;
    /// Trial `job` could not run.
    fn failed(&self, error: TrialError) -> ControlFlow<()>;
}

/// Why the runner could not run at all.
#[derive(Debug, thiserror::Error)]
pub enum RunnerError {
    /// An external plugin library of a task could not be loaded.
    #[error("plugin library {path}: {message}")]
    Plugin {
        /// The library.
        path: String,
        /// Why.
        message: String,
    },
    /// A task's executor could not be built.
    #[error("{0}")]
    Build(#[from] crate::diag::Diagnostics),
    /// The sink could not prepare an executor (build what it attaches).
    #[error("{}", Chain(.0))]
    Prepare(#[source] PluginError),
    /// A worker thread panicked.
    #[error("a worker thread panicked")]
    Panicked,
}

/// Builds the executor of `task` from the run's registry, plus the task's plugin libraries when
/// it names any (those go into a copy: the factories are shared, the libraries stay loaded).
fn build(
    task: &LoadedTask,
    base: &Registry,
    record_trace: bool,
    sink: &dyn TrialSink,
) -> Result<Executor, RunnerError> {
    let with_libraries;
    let registry = if task.spec.plugins.is_empty() {
        base
    } else {
        let mut r = base.clone();
        for lib in &task.spec.plugins {
            let path = crate::files::relative(&task.path, lib);
            r.load(&path).map_err(|e| RunnerError::Plugin {
                path: path.display().to_string(),
                message: e.to_string(),
            })?;
        }
        with_libraries = r;
        &with_libraries
    };
    let mut exec = task.build_executor(registry, record_trace)?;
    sink.prepare(&mut exec, registry).map_err(RunnerError::Prepare)?;
    Ok(exec)
}

/// Runs `jobs` over `workers` threads. Jobs are taken in order, so a worker that runs jobs of
/// one task back to back keeps its executor; a job of another task rebuilds it (give the jobs
/// grouped by task). `registry_factory` is called once, before the workers start, and the
/// registry it makes is shared by them (factories are `Send + Sync`). The first setup error stops
/// the run and is returned; trials that could not start go to [`TrialSink::failed`] and the run
/// goes on.
pub fn run_trials(
    tasks: &[&LoadedTask],
    registry_factory: &(dyn Fn() -> Registry + Sync),
    jobs: &[TrialJob],
    workers: usize,
    record_trace: bool,
    sink: &dyn TrialSink,
) -> Result<(), RunnerError> {
    let registry = registry_factory();
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let worker = || -> Result<(), RunnerError> {
        let mut current: Option<(usize, Executor)> = None;
        while !stop.load(Ordering::Relaxed) {
            let i = next.fetch_add(1, Ordering::Relaxed);
            let Some(job) = jobs.get(i) else { return Ok(()) };
            let Some(task) = tasks.get(job.task) else {
                let message = format!("job {i} names task {} of {}", job.task, tasks.len());
                if sink.failed(TrialError { job: i, seed: job.seed, message }).is_break() {
                    stop.store(true, Ordering::Relaxed);
                }
                continue;
            };
            if current.as_ref().map(|(t, _)| *t) != Some(job.task) {
                // Drop the old executor (its simulator) before building the next.
                drop(current.take());
                match build(task, &registry, record_trace, sink) {
                    Ok(e) => current = Some((job.task, e)),
                    Err(e) => {
                        stop.store(true, Ordering::Relaxed);
                        return Err(e);
                    }
                }
            }
            let Some((_, exec)) = current.as_mut() else { continue };
            tracing::info!(
                "seed {}: trial starting ({})",
                job.seed,
                task.spec.name.as_deref().unwrap_or("unnamed task")
            );
            let flow = match exec.run_trial_seeded(job.seed, job.policy_seed) {
                Ok(o) => sink.finished(i, o, exec),
                Err(e) => sink.failed(TrialError { job: i, seed: job.seed, message: e.to_string() }),
            };
            if flow.is_break() {
                stop.store(true, Ordering::Relaxed);
            }
        }
        Ok(())
    };
    let n = workers.max(1).min(jobs.len().max(1));
    let results: Vec<Result<(), RunnerError>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..n).map(|_| s.spawn(worker)).collect();
        handles.into_iter().map(|h| h.join().unwrap_or(Err(RunnerError::Panicked))).collect()
    });
    results.into_iter().collect()
}

/// The policy seed of trial `trial` of a pose seeded `seed`: trial 0 uses the pose's own seed
/// (so it is the trial `tacdiff run --seed` gives), later ones a SplitMix64 mix of both, so
/// repeated trials of one pose differ only in the policy's sampling noise.
pub fn policy_seed(seed: u64, trial: u32) -> u64 {
    if trial == 0 {
        return seed;
    }
    let mut z = seed ^ u64::from(trial).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::policy_seed;

    #[test]
    fn trial_zero_keeps_the_pose_seed_and_later_trials_differ() {
        assert_eq!(policy_seed(100_000, 0), 100_000);
        let a = policy_seed(100_000, 1);
        let b = policy_seed(100_000, 2);
        assert_ne!(a, 100_000);
        assert_ne!(a, b);
        assert_ne!(policy_seed(100_001, 1), a);
        assert_eq!(policy_seed(100_000, 1), a);
    }
}
