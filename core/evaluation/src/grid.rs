//! The config expanded: cells (policy x variant x rate x filter x object, each a loaded task),
//! their trial units (pose x trial), the config hash, and deterministic shards of the units.

use crate::config::{ConfigFile, ExperimentConfig};
use crate::error::EvalError;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use tacdiff_core::diag::{Diagnostic, Diagnostics};
use tacdiff_core::plugin::Registry;
use tacdiff_core::task::{LoadedTask, Override, load_task};

/// Backends whose actions do not depend on a seed: a pose of theirs runs once and counts for
/// each of its trials.
pub const DETERMINISTIC_BACKENDS: [&str; 3] = ["expert", "replay", "constant"];

/// What a cell is, as stored with the results and printed in the report.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
pub struct Cell {
    /// The policy entry's label.
    pub policy: String,
    /// The paper row printed beside it.
    pub paper: Option<String>,
    /// Native backend precision (`-` when the task has no diffusion backend).
    pub variant: String,
    /// Virtual-time inference rate [Hz] (none: measured, or no policy).
    pub rate_hz: Option<f64>,
    /// The filter (`-` when the task has no policy, so no filter acts).
    pub filter: String,
    /// The object.
    pub object: String,
    /// Whether its actions ignore the seed (no policy, or a deterministic backend).
    pub deterministic: bool,
    /// The task file.
    pub task_file: String,
}

impl Cell {
    /// The report's row: `DF1 f16 141.8 Hz hold`, `expert`.
    pub fn row(&self) -> String {
        let mut s = self.policy.clone();
        if self.variant != "-" {
            s.push(' ');
            s.push_str(&self.variant);
        }
        if let Some(r) = self.rate_hz {
            s.push_str(&format!(" {r} Hz"));
        }
        if self.filter != "-" {
            s.push(' ');
            s.push_str(&self.filter);
        }
        s
    }
}

/// One trial to run: pose `pose` of cell `cell`, trial `trial` of that pose.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Unit {
    /// Cell index.
    pub cell: usize,
    /// Pose index (seed = evaluation_base + pose).
    pub pose: u32,
    /// Trial of the pose.
    pub trial: u32,
}

/// A slice `index/count` of the units: unit k belongs to shard `k % count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// 0-based index.
    pub index: u32,
    /// Number of shards.
    pub count: u32,
}

impl Shard {
    /// The whole grid.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses `I/N` (0 <= I < N): what `$SLURM_ARRAY_TASK_ID/N` and `$JOB_COMPLETION_INDEX/N` give.
    pub fn parse(s: &str) -> Result<Self, EvalError> {
        let bad =
            || EvalError::Argument(format!("--shard `{s}`: expected I/N with 0 <= I < N, for example 0/4"));
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (u32, u32) =
            (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }

    /// Whether unit number `k` (in grid order) is this shard's.
    pub fn holds(&self, k: usize) -> bool {
        k % self.count as usize == self.index as usize
    }
}

/// The expanded config.
pub struct Grid {
    /// The cells, in config order (policy, variant, rate, filter, object).
    pub cells: Vec<Cell>,
    /// Each cell's task.
    pub tasks: Vec<LoadedTask>,
    /// Seed of pose 0.
    pub evaluation_base: u64,
    /// Poses per cell.
    pub poses: u32,
    /// Trials per pose.
    pub trials_per_pose: u32,
    /// Hash of the config and the task and tree files it uses.
    pub hash: String,
}

fn fnv1a(bytes: &[u8], mut h: u64) -> u64 {
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Errors a task reports about its overrides (at `<command line>`, column = the override's
/// number) belong to the config key that made that override (`origins`); errors the task's own
/// checks find after the overrides say which entry's overrides were applied.
fn relocate(d: Diagnostics, cfg: &ExperimentConfig, entry: usize, origins: &[String]) -> Diagnostics {
    let entry_at = cfg.source.error(&format!("policies[{entry}]"), "");
    Diagnostics(
        d.0.into_iter()
            .map(|x| {
                if x.file == std::path::Path::new("<command line>") {
                    let key = origins
                        .get(x.col.saturating_sub(1))
                        .filter(|_| x.message.starts_with("--set"))
                        .map_or_else(|| format!("policies[{entry}]"), Clone::clone);
                    cfg.source.error(&key, format!("{} (an override of this entry)", x.message))
                } else {
                    Diagnostic {
                        message: format!(
                            "{} (with the overrides of {}:{}:{})",
                            x.message,
                            entry_at.file.display(),
                            entry_at.line,
                            entry_at.col
                        ),
                        ..x
                    }
                }
            })
            .collect(),
    )
}

impl Grid {
    /// Loads every cell's task with its overrides (into `registry`, which checks the plugin
    /// names and parameters) and hashes what the results depend on.
    pub fn build(cfg: &ExperimentConfig, registry: &mut Registry) -> Result<Grid, EvalError> {
        let f = &cfg.file;
        let mut cells = Vec::new();
        let mut tasks = Vec::new();
        let mut diags = Diagnostics::default();
        // The description is prose: editing it keeps the results.
        let hashed_config = ConfigFile { description: None, ..f.clone() };
        let mut h = fnv1a(
            serde_json::to_string(&hashed_config).unwrap_or_default().as_bytes(),
            0xcbf2_9ce4_8422_2325,
        );
        let mut hashed: Vec<PathBuf> = Vec::new();
        for (i, p) in f.policies.iter().enumerate() {
            let variants: Vec<Option<&String>> =
                if p.variants.is_empty() { vec![None] } else { p.variants.iter().map(Some).collect() };
            let rates: Vec<Option<f64>> = if p.rates_hz.is_empty() {
                vec![None]
            } else {
                p.rates_hz.iter().copied().map(Some).collect()
            };
            let filters: Vec<Option<&String>> =
                if p.filters.is_empty() { vec![None] } else { p.filters.iter().map(Some).collect() };
            for v in &variants {
                for r in &rates {
                    for x in &filters {
                        for o in &f.objects {
                            let Some(t) = cfg.task_for(p, o) else { continue };
                            let path = cfg.resolve(&t);
                            let mut ov = Vec::new();
                            // The config key of each override, for its errors.
                            let mut origins = Vec::new();
                            if let Some(m) = &p.model {
                                origins.push(format!("policies[{i}].model"));
                                let abs = cfg.resolve(m);
                                let abs = std::fs::canonicalize(&abs).unwrap_or(abs);
                                ov.push(Override {
                                    key: "policy.params.model".into(),
                                    value: format!("'{}'", abs.display().to_string().replace('\'', "''")),
                                });
                            }
                            if let Some(v) = v {
                                origins.push(format!("policies[{i}].variants"));
                                ov.push(Override {
                                    key: "policy.params.precision".into(),
                                    value: (*v).clone(),
                                });
                            }
                            if let Some(r) = r {
                                origins.push(format!("policies[{i}].rates_hz"));
                                ov.push(Override { key: "policy.rate_hz".into(), value: r.to_string() });
                            }
                            if let Some(x) = x {
                                origins.push(format!("policies[{i}].filters"));
                                ov.push(Override { key: "filter.plugin".into(), value: (*x).clone() });
                            }
                            for (j, s) in p.set.iter().enumerate() {
                                if let Ok(o) = Override::parse(s) {
                                    origins.push(format!("policies[{i}].set[{j}]"));
                                    ov.push(o);
                                }
                            }
                            let task = match load_task(&path, &ov, registry) {
                                Ok(t) => t,
                                Err(d) => {
                                    diags.extend(relocate(d, cfg, i, &origins));
                                    continue;
                                }
                            };
                            // The results depend on the task, its object and every tree file
                            // (subtrees included), each hashed once, in grid order.
                            let mut files = vec![path.clone()];
                            files.extend(task.object_file.iter().cloned());
                            files.extend(task.tree.nodes.iter().map(|n| n.source.file().to_path_buf()));
                            for file in files {
                                if !hashed.contains(&file) {
                                    h = fnv1a(&std::fs::read(&file).unwrap_or_default(), h);
                                    hashed.push(file);
                                }
                            }
                            let policy = task.spec.policy.as_ref();
                            let variant = policy
                                .filter(|p| !DETERMINISTIC_BACKENDS.contains(&p.backend.as_str()))
                                .map(|p| {
                                    p.params
                                        .get("precision")
                                        .and_then(|v| v.as_str())
                                        .unwrap_or("f32")
                                        .to_string()
                                })
                                .unwrap_or_else(|| "-".into());
                            cells.push(Cell {
                                policy: p.label.clone(),
                                paper: p.paper.clone(),
                                variant,
                                rate_hz: policy.and_then(|p| p.rate_hz),
                                filter: if policy.is_some() {
                                    task.spec.filter.plugin.clone()
                                } else {
                                    "-".into()
                                },
                                object: o.clone(),
                                deterministic: policy
                                    .is_none_or(|p| DETERMINISTIC_BACKENDS.contains(&p.backend.as_str())),
                                task_file: t,
                            });
                            tasks.push(task);
                        }
                    }
                }
            }
        }
        if !diags.is_empty() {
            return Err(EvalError::Invalid(diags));
        }
        Ok(Grid {
            cells,
            tasks,
            evaluation_base: f.seeds.evaluation_base,
            poses: f.seeds.poses,
            trials_per_pose: f.trials_per_pose,
            hash: format!("{h:016x}"),
        })
    }

    /// Every unit, in grid order: cell, pose, trial. A deterministic cell has one unit per pose.
    pub fn units(&self) -> Vec<Unit> {
        units_of(&self.cells, self.poses, self.trials_per_pose)
    }
}

/// The units of `cells` (see [`Grid::units`]).
pub fn units_of(cells: &[Cell], poses: u32, trials_per_pose: u32) -> Vec<Unit> {
    let mut out = Vec::new();
    for (c, cell) in cells.iter().enumerate() {
        let trials = if cell.deterministic { 1 } else { trials_per_pose };
        for pose in 0..poses {
            for trial in 0..trials {
                out.push(Unit { cell: c, pose, trial });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::Shard;

    #[test]
    fn shards_parse_and_partition() {
        assert!(Shard::parse("2/2").is_err());
        assert!(Shard::parse("0/0").is_err());
        assert!(Shard::parse("x").is_err());
        let shards: Vec<Shard> =
            (0..3).map(|i| Shard::parse(&format!("{i}/3")).unwrap_or(Shard::ALL)).collect();
        for k in 0..20 {
            assert_eq!(shards.iter().filter(|s| s.holds(k)).count(), 1);
        }
    }
}
