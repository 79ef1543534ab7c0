//! The experiment config (YAML): which policies, objects, seeds and trials. Checked like task
//! files: every problem is a `FILE:LINE:COL: message`, all of them reported before failing.

use crate::error::EvalError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tacdiff_core::diag::{Diagnostics, SourceMap, file_error, yaml_error};
use tacdiff_core::task::Override;

/// Lowest evaluation seed. `tacdiff collect` (demonstrations) and `tacdiff optimize` use seeds
/// below it (0.. and 1000..), so no evaluated pose was seen in training or tuning.
pub const MIN_EVALUATION_SEED: u64 = 100_000;

/// Most poses per cell.
pub const MAX_POSES: u32 = 100_000;

/// Most trials per pose.
pub const MAX_TRIALS_PER_POSE: u32 = 100;

/// Precisions of the native backend (`policy.params.precision`).
pub const VARIANTS: [&str; 4] = ["f32", "f16", "bf16", "int8"];

/// The seeds of an experiment.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SeedSpec {
    /// Seed of the first pose; pose i uses `evaluation_base + i`. At least
    /// [`MIN_EVALUATION_SEED`].
    pub evaluation_base: u64,
    /// Poses (seeded hole perturbations) per cell.
    pub poses: u32,
}

/// One policy entry: a task file per object, with overrides.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PolicyEntry {
    /// Row label in the report (`DF1`, `expert`).
    pub label: String,
    /// The paper's row to print beside this one (`DF1`..`DF4`, `expert`).
    #[serde(default)]
    pub paper: Option<String>,
    /// Task file, relative to the config; `{object}` is replaced by each object's name.
    #[serde(default)]
    pub task: Option<String>,
    /// Task file per object, relative to the config (instead of `task`); objects left out are
    /// not run with this policy.
    #[serde(default)]
    pub tasks: BTreeMap<String, String>,
    /// The model file (relative to the config), set as `policy.params.model`.
    #[serde(default)]
    pub model: Option<String>,
    /// Native backend precisions to run (`policy.params.precision`); none: the task's.
    #[serde(default)]
    pub variants: Vec<String>,
    /// Virtual-time inference rates [Hz] to run (`policy.rate_hz`); none: the task's.
    #[serde(default)]
    pub rates_hz: Vec<f64>,
    /// Filters to run (`filter.plugin`, `ds` and `hold` for the ablation); none: the task's.
    #[serde(default)]
    pub filters: Vec<String>,
    /// More `--set`-style overrides, `KEY=VALUE`.
    #[serde(default)]
    pub set: Vec<String>,
}

/// An experiment config file.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ConfigFile {
    /// A name for the report.
    #[serde(default)]
    pub name: Option<String>,
    /// What it is for.
    #[serde(default)]
    pub description: Option<String>,
    /// The seeds.
    pub seeds: SeedSpec,
    /// Trials per pose (they differ in the policy's sampling noise).
    pub trials_per_pose: u32,
    /// Object names (the paper's: cuboid, key, cyl-s, cyl-l, prism), in column order.
    pub objects: Vec<String>,
    /// The policies, in row order.
    pub policies: Vec<PolicyEntry>,
}

/// A checked config, paths resolved.
#[derive(Clone, Debug)]
pub struct ExperimentConfig {
    /// The config file.
    pub path: PathBuf,
    /// Its contents.
    pub file: ConfigFile,
    /// Where each key was written, for later errors (a task that fails to load).
    pub source: std::sync::Arc<SourceMap>,
}

impl ExperimentConfig {
    /// The config's name (its `name`, else the file stem).
    pub fn name(&self) -> String {
        self.file.name.clone().unwrap_or_else(|| {
            self.path.file_stem().map_or_else(|| "experiment".into(), |s| s.to_string_lossy().into_owned())
        })
    }

    /// `p` (from the config) relative to the config's folder.
    pub fn resolve(&self, p: &str) -> PathBuf {
        tacdiff_core::tree::load::relative(&self.path, p)
    }

    /// The task file of `entry` for `object`.
    pub fn task_for(&self, entry: &PolicyEntry, object: &str) -> Option<String> {
        entry
            .tasks
            .get(object)
            .cloned()
            .or_else(|| entry.task.as_ref().map(|t| t.replace("{object}", object)))
    }
}

fn name_ok(s: &str) -> bool {
    !s.is_empty() && s.len() <= 64 && s.chars().all(|c| c.is_ascii_alphanumeric() || "-_.+".contains(c))
}

/// Reads and checks a config: the shape, the seed range, that names are unique, and that every
/// task and model file it names exists. Tasks are loaded later ([`crate::grid::Grid::build`]).
pub fn load_config(path: &Path) -> Result<ExperimentConfig, EvalError> {
    let text = tacdiff_core::files::read_text(path).map_err(|e| {
        EvalError::Invalid(
            file_error(path, if e.not_found { e.message } else { format!("cannot read config: {e}") }).into(),
        )
    })?;
    let file: ConfigFile =
        serde_yaml::from_str(&text).map_err(|e| EvalError::Invalid(yaml_error(path, &e).into()))?;
    let source = std::sync::Arc::new(SourceMap::new(path, &text));
    let cfg = ExperimentConfig { path: path.to_path_buf(), file, source };
    let d = check(&cfg);
    if d.is_empty() { Ok(cfg) } else { Err(EvalError::Invalid(d)) }
}

fn check(cfg: &ExperimentConfig) -> Diagnostics {
    let (f, map) = (&cfg.file, &cfg.source);
    let mut d = Diagnostics::default();
    if f.seeds.evaluation_base < MIN_EVALUATION_SEED {
        d.push(map.error(
            "seeds.evaluation_base",
            format!(
                "evaluation seeds must start at {MIN_EVALUATION_SEED} or above, got {}: demonstrations \
                 (tacdiff collect) and optimisation (tacdiff optimize) use the seeds below",
                f.seeds.evaluation_base
            ),
        ));
    }
    if f.seeds.poses == 0 || f.seeds.poses > MAX_POSES {
        d.push(map.error("seeds.poses", format!("poses must be 1..={MAX_POSES}, got {}", f.seeds.poses)));
    }
    if f.trials_per_pose == 0 || f.trials_per_pose > MAX_TRIALS_PER_POSE {
        d.push(map.error(
            "trials_per_pose",
            format!("trials_per_pose must be 1..={MAX_TRIALS_PER_POSE}, got {}", f.trials_per_pose),
        ));
    }
    if f.objects.is_empty() {
        d.push(map.error("objects", "name at least one object"));
    }
    for (i, o) in f.objects.iter().enumerate() {
        if !name_ok(o) {
            d.push(
                map.error(
                    &format!("objects[{i}]"),
                    format!("object name `{o}`: use letters, digits, - _ . +"),
                ),
            );
        } else if f.objects[..i].contains(o) {
            d.push(map.error(&format!("objects[{i}]"), format!("object `{o}` is named twice")));
        }
    }
    if f.policies.is_empty() {
        d.push(map.error("policies", "name at least one policy"));
    }
    for (i, p) in f.policies.iter().enumerate() {
        let at = |k: &str| format!("policies[{i}].{k}");
        if !name_ok(&p.label) {
            d.push(map.error(&at("label"), format!("label `{}`: use letters, digits, - _ . +", p.label)));
        } else if f.policies[..i].iter().any(|q| q.label == p.label) {
            d.push(map.error(&at("label"), format!("label `{}` is used twice", p.label)));
        }
        if let Some(r) = &p.paper
            && crate::paper::novel_average(r).is_none()
        {
            d.push(map.error(
                &at("paper"),
                format!("paper row `{r}`: the paper has DF1, DF2, DF3, DF4 and expert"),
            ));
        }
        match (&p.task, p.tasks.is_empty()) {
            (None, true) => {
                d.push(map.error(&format!("policies[{i}]"), "give `task` (with `{object}`) or `tasks`"))
            }
            (Some(_), false) => d.push(map.error(&at("tasks"), "give `task` or `tasks`, not both")),
            _ => {}
        }
        for k in p.tasks.keys() {
            if !f.objects.contains(k) {
                d.push(map.error(&format!("policies[{i}].tasks.{k}"), format!("`{k}` is not in `objects`")));
            }
        }
        for o in &f.objects {
            let key = if p.tasks.is_empty() { at("task") } else { format!("policies[{i}].tasks.{o}") };
            // A `tasks` map may leave objects out: the policy is not run on them.
            if let Some(t) = cfg.task_for(p, o) {
                let file = cfg.resolve(&t);
                if !file.is_file() {
                    d.push(
                        map.error(
                            &key,
                            format!("task file {} (object `{o}`) does not exist", file.display()),
                        ),
                    );
                }
            }
        }
        if let Some(m) = &p.model {
            let file = cfg.resolve(m);
            if !file.is_file() {
                d.push(map.error(
                    &at("model"),
                    format!(
                        "model file {} does not exist: train it (tacdiff train) or ship it there",
                        file.display()
                    ),
                ));
            }
        }
        for (j, v) in p.variants.iter().enumerate() {
            if !VARIANTS.contains(&v.as_str()) {
                d.push(map.error(
                    &format!("policies[{i}].variants[{j}]"),
                    format!("variant `{v}`: one of {VARIANTS:?}"),
                ));
            }
        }
        for (j, r) in p.rates_hz.iter().enumerate() {
            if !(r.is_finite() && *r > 0.0 && *r <= 1000.0) {
                d.push(map.error(
                    &format!("policies[{i}].rates_hz[{j}]"),
                    format!("rate {r} Hz: must be in (0, 1000] (the control rate)"),
                ));
            }
        }
        for (j, x) in p.filters.iter().enumerate() {
            if !name_ok(x) {
                d.push(map.error(&format!("policies[{i}].filters[{j}]"), format!("filter name `{x}`")));
            }
        }
        for (j, s) in p.set.iter().enumerate() {
            if let Err(m) = Override::parse(s) {
                d.push(map.error(&format!("policies[{i}].set[{j}]"), m.to_string()));
            }
        }
    }
    d
}
