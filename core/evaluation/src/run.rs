//! Runs a shard's missing trials through the one trial runner and stores each as it ends.

use crate::config::ExperimentConfig;
use crate::error::EvalError;
use crate::grid::{Grid, Shard, Unit};
use crate::store::{self, Meta, TrialRecord};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;
use tacdiff_core::executor::{Executor, TrialOutcome};
use tacdiff_core::plugin::Registry;
use tacdiff_core::runner::{TrialError, TrialJob, TrialSink, policy_seed, run_trials};

/// How to run.
#[derive(Clone, Copy, Debug)]
pub struct RunOptions {
    /// Worker threads.
    pub jobs: usize,
    /// The slice of the grid to run.
    pub shard: Shard,
    /// Delete the folder's results (of any config) first.
    pub restart: bool,
}

/// Where a run stands, after each trial.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Trials of this run finished (stored or failed).
    pub done: usize,
    /// Trials this run has to do.
    pub to_do: usize,
    /// Successes among those finished.
    pub successes: usize,
}

/// What a run did.
#[derive(Clone, Debug)]
pub struct RunSummary {
    /// Units of the whole grid.
    pub grid_units: usize,
    /// Units of this shard.
    pub shard_units: usize,
    /// Units of this shard already stored when the run started (skipped).
    pub skipped: usize,
    /// Units run and stored now.
    pub ran: usize,
    /// Trials that could not run or be stored (they run again on a rerun).
    pub errors: Vec<String>,
    /// Leftovers of a killed run, removed.
    pub removed: Vec<PathBuf>,
    /// Wall time [s].
    pub wall_s: f64,
}

/// The folder's meta for `grid`.
pub fn meta_for(cfg: &ExperimentConfig, grid: &Grid) -> Meta {
    Meta {
        format: store::FORMAT,
        name: cfg.name(),
        config_file: cfg.path.display().to_string(),
        config_hash: grid.hash.clone(),
        evaluation_base: grid.evaluation_base,
        poses: grid.poses,
        trials_per_pose: grid.trials_per_pose,
        cells: grid.cells.clone(),
    }
}

/// Files this crate writes into an output folder (besides `trials/`).
pub const OUTPUTS: [&str; 9] = [
    "experiment.json",
    crate::filter_trial::FILE,
    "filter_effect.png",
    "results.csv",
    "report.md",
    "time_boxplot.png",
    "efficiency.png",
    "filter_ablation.png",
    "success_vs_rate.png",
];

/// Deletes what a run or merge wrote into `dir` (its trials and outputs); nothing else.
pub fn remove_outputs(dir: &Path) -> Result<(), EvalError> {
    let trials = dir.join("trials");
    if trials.is_dir() {
        std::fs::remove_dir_all(&trials).map_err(EvalError::io(&trials))?;
    }
    for f in OUTPUTS {
        let p = dir.join(f);
        if p.exists() {
            std::fs::remove_file(&p).map_err(EvalError::io(&p))?;
        }
    }
    Ok(())
}

/// Opens `dir` for `meta`: creates it, or checks that it holds results of the same config
/// (refused otherwise, unless `restart`, which deletes them).
pub fn open_dir(dir: &Path, meta: &Meta, restart: bool) -> Result<(), EvalError> {
    std::fs::create_dir_all(dir.join("trials")).map_err(EvalError::io(dir))?;
    match store::read_meta(dir) {
        Ok(Some(m)) if m.config_hash == meta.config_hash && !restart => return Ok(()),
        Ok(Some(m)) if !restart => {
            return Err(EvalError::OtherConfig {
                dir: dir.to_path_buf(),
                found: m.config_hash,
                expected: meta.config_hash.clone(),
            });
        }
        Err(e) if !restart => return Err(e),
        _ => {}
    }
    if restart {
        remove_outputs(dir)?;
        std::fs::create_dir_all(dir.join("trials")).map_err(EvalError::io(dir))?;
    }
    store::write_meta(dir, meta)
}

struct Sink<'a> {
    dir: &'a Path,
    grid: &'a Grid,
    units: &'a [Unit],
    jobs: &'a [TrialJob],
    done: AtomicUsize,
    successes: AtomicUsize,
    ran: AtomicUsize,
    errors: Mutex<Vec<String>>,
    progress: &'a (dyn Fn(&Progress) + Sync),
}

impl Sink<'_> {
    fn report(&self) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        (self.progress)(&Progress {
            done,
            to_do: self.units.len(),
            successes: self.successes.load(Ordering::Relaxed),
        });
    }

    fn error(&self, m: String) {
        self.errors.lock().unwrap_or_else(|p| p.into_inner()).push(m);
    }
}

impl TrialSink for Sink<'_> {
    fn finished(&self, job: usize, o: TrialOutcome, _exec: &Executor) -> ControlFlow<()> {
        let (Some(u), Some(j)) = (self.units.get(job), self.jobs.get(job)) else {
            return ControlFlow::Break(());
        };
        let r = TrialRecord {
            cell: u.cell,
            pose: u.pose,
            trial: u.trial,
            seed: j.seed,
            policy_seed: j.policy_seed,
            success: o.success,
            time_s: o.time_s,
            depth_m: o.depth_m,
            end_reason: o.end_text(),
            end_kind: o.reason.kind().to_string(),
            end_node: o.context.node.clone(),
            end_phase: o.context.phase.clone(),
            config_hash: self.grid.hash.clone(),
        };
        let flow = match store::store_trial(self.dir, &r) {
            Ok(()) => {
                self.ran.fetch_add(1, Ordering::Relaxed);
                if o.success {
                    self.successes.fetch_add(1, Ordering::Relaxed);
                }
                ControlFlow::Continue(())
            }
            // A folder that cannot be written stops the run: every later trial would be lost.
            Err(e) => {
                self.error(e.to_string());
                ControlFlow::Break(())
            }
        };
        self.report();
        flow
    }

    fn failed(&self, e: TrialError) -> ControlFlow<()> {
        let at = self.units.get(e.job).map_or_else(String::new, |u| {
            let c = &self.grid.cells[u.cell];
            format!("{} on {}, pose {} trial {}: ", c.row(), c.object, u.pose, u.trial)
        });
        self.error(format!("{at}seed {}: {}", e.seed, e.message));
        self.report();
        ControlFlow::Continue(())
    }
}

/// Runs the trials of `options.shard` not yet stored in `out` and stores each as it ends.
/// `progress` is called after each trial (on a worker thread).
pub fn run_experiment(
    cfg: &ExperimentConfig,
    grid: &Grid,
    out: &Path,
    options: &RunOptions,
    registry_factory: &(dyn Fn() -> Registry + Sync),
    progress: &(dyn Fn(&Progress) + Sync),
) -> Result<RunSummary, EvalError> {
    let started = Instant::now();
    let meta = meta_for(cfg, grid);
    open_dir(out, &meta, options.restart)?;
    let loaded = store::load_trials(out, &grid.hash)?;
    let all = grid.units();
    let shard: Vec<Unit> =
        all.iter().enumerate().filter(|(k, _)| options.shard.holds(*k)).map(|(_, u)| *u).collect();
    let todo: Vec<Unit> = shard.iter().filter(|u| !loaded.records.contains_key(u)).copied().collect();
    let jobs: Vec<TrialJob> = todo
        .iter()
        .map(|u| {
            let seed = grid.evaluation_base + u64::from(u.pose);
            TrialJob { task: u.cell, seed, policy_seed: policy_seed(seed, u.trial) }
        })
        .collect();
    let sink = Sink {
        dir: out,
        grid,
        units: &todo,
        jobs: &jobs,
        done: AtomicUsize::new(0),
        successes: AtomicUsize::new(0),
        ran: AtomicUsize::new(0),
        errors: Mutex::new(Vec::new()),
        progress,
    };
    let tasks: Vec<&tacdiff_core::task::LoadedTask> = grid.tasks.iter().collect();
    run_trials(&tasks, registry_factory, &jobs, options.jobs, false, &sink)?;
    Ok(RunSummary {
        grid_units: all.len(),
        shard_units: shard.len(),
        skipped: shard.len() - todo.len(),
        ran: sink.ran.load(Ordering::Relaxed),
        errors: sink.errors.into_inner().unwrap_or_else(|p| p.into_inner()),
        removed: loaded.removed,
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// Joins the trials of `dirs` (shards of one config) into `out`: the trial files are copied,
/// `experiment.json` written. Refuses folders of different config hashes, and two folders that
/// hold the same trial with different results.
pub fn merge(dirs: &[PathBuf], out: &Path, restart: bool) -> Result<Meta, EvalError> {
    let mut first: Option<(PathBuf, Meta)> = None;
    let mut records = std::collections::BTreeMap::new();
    for d in dirs {
        let m = store::read_meta(d)?.ok_or_else(|| EvalError::Corrupt {
            path: d.join("experiment.json"),
            message: "missing: not the output folder of `tacdiff experiment`".into(),
        })?;
        if let Some((f, fm)) = &first {
            if fm.config_hash != m.config_hash {
                return Err(EvalError::MergeMismatch {
                    dir: d.clone(),
                    found: m.config_hash,
                    first: f.clone(),
                    expected: fm.config_hash.clone(),
                });
            }
        } else {
            first = Some((d.clone(), m.clone()));
        }
        for (u, r) in store::load_trials(d, &m.config_hash)?.records {
            match records.get(&u) {
                Some(old) if old != &r => {
                    return Err(EvalError::Corrupt {
                        path: store::trial_file(d, &u),
                        message: "the same trial is stored with another result in an earlier folder".into(),
                    });
                }
                _ => {
                    records.insert(u, r);
                }
            }
        }
    }
    let Some((_, meta)) = first else {
        return Err(EvalError::Argument("merge: name at least one folder".into()));
    };
    open_dir(out, &meta, restart)?;
    // The traced trial of the filter figure, from the shard that recorded it.
    if let Some(src) = dirs.iter().map(|d| d.join(crate::filter_trial::FILE)).find(|p| p.is_file()) {
        let dst = out.join(crate::filter_trial::FILE);
        if src != dst {
            let bytes = std::fs::read(&src).map_err(EvalError::io(&src))?;
            store::write_atomic(&dst, &bytes)?;
        }
    }
    let existing = store::load_trials(out, &meta.config_hash)?.records;
    for (u, r) in &records {
        if existing.get(u) != Some(r) {
            store::store_trial(out, r)?;
        }
    }
    Ok(meta)
}
