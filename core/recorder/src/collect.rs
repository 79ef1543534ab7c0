//! [`collect`]: expert trials on worker threads, written in episode order as they finish.

use crate::error::{RecorderError, Result};
use crate::schema::{DATA_FILE_SIZE_MB, FPS};
use crate::writer::{
    DatasetIdentity, DatasetMeta, DatasetTotals, EpisodeInput, EpisodeRecord, EquivalentSpec, LeRobotWriter,
    ResumeInfo,
};
use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Instant;
use tacdiff_core::command::{Command, FeedForward};
use tacdiff_core::executor::DisturbanceSpec;
use tacdiff_core::executor::{Executor, Trace, TrialOutcome};
use tacdiff_core::observation::Observation;
use tacdiff_core::params::{ExprContext, Params};
use tacdiff_core::plugin::{PluginError, Registry};
use tacdiff_core::primitive::TickContext;
use tacdiff_core::robot::RobotState;
use tacdiff_core::runner::{TrialError, TrialJob, TrialSink, run_trials};
use tacdiff_core::script::{ScriptEngine, ScriptLimits, Signals};
use tacdiff_core::spatial::Pose;
use tacdiff_core::task::LoadedTask;
use tacdiff_core::tree::TreeRuntime;
use tacdiff_core::tree::load::{NodeKind, TreeDef, load_tree};

/// The policy primitive the `action.equivalent` column is recorded against (`collect
/// --equivalent-for TREE`): each worker builds its own instance from `primitive` and `params`.
#[derive(Clone, Debug)]
pub struct EquivalentReference {
    /// What the dataset's metadata says about it.
    pub spec: EquivalentSpec,
    /// The primitive's name.
    pub primitive: String,
    /// Its checked parameters.
    pub params: Params,
}

/// The primitive of a policy tree whose command the equivalent action is expressed against.
pub const EQUIVALENT_PRIMITIVE: &str = "policy_insert";

/// Reads `tree` with the task's `vars` (subtrees inlined, parameters checked), with the script
/// engine it was read with.
fn load_checked(
    tree: &Path,
    registry: &Registry,
    vars: &std::collections::BTreeMap<String, f64>,
) -> std::result::Result<(ScriptEngine, TreeDef), String> {
    let engine = ScriptEngine::new(std::sync::Arc::new(Signals::default()), ScriptLimits::default());
    let def = load_tree(tree, registry, &ExprContext { engine: &engine, vars: Some(vars) })
        .map_err(|d| d.to_string())?;
    Ok((engine, def))
}

/// Reads the policy tree `tree` (subtrees inlined, parameters checked, `vars` the task's
/// variables) and returns its one `policy_insert` leaf as the reference of the equivalent
/// action, with the stiffness and damping its command sets. A tree with none, or with more
/// than one, is refused: the reference would be ambiguous.
pub fn equivalent_reference(
    tree: &Path,
    registry: &Registry,
    vars: &std::collections::BTreeMap<String, f64>,
) -> std::result::Result<EquivalentReference, String> {
    let (_, def) = load_checked(tree, registry, vars)?;
    let leaves: Vec<&Params> = def
        .nodes
        .iter()
        .filter_map(|n| match &n.kind {
            NodeKind::Action { primitive, params } if primitive == EQUIVALENT_PRIMITIVE => Some(params),
            _ => None,
        })
        .collect();
    let params = match leaves.as_slice() {
        [p] => (*p).clone(),
        [] => {
            return Err(format!(
                "{}: the tree has no `{EQUIVALENT_PRIMITIVE}` action, so it defines no policy impedance to \
                 record the equivalent action against",
                tree.display()
            ));
        }
        more => {
            return Err(format!(
                "{}: the tree has {} `{EQUIVALENT_PRIMITIVE}` actions; the equivalent action needs exactly one",
                tree.display(),
                more.len()
            ));
        }
    };
    let factory = registry
        .primitive(EQUIVALENT_PRIMITIVE)
        .ok_or_else(|| format!("no primitive `{EQUIVALENT_PRIMITIVE}` in the registry"))?;
    // Its impedance as its own command states it (it does not depend on the state).
    let mut p =
        factory.create(&params).map_err(|e| format!("{}: {EQUIVALENT_PRIMITIVE}: {e}", tree.display()))?;
    let (state, obs, hole) = (RobotState::default(), Observation([0.0; 18]), Pose::identity());
    let ctx =
        TickContext { time_s: 0.0, dt_s: 1e-3, state: &state, observation: &obs, hole: &hole, depth_m: 0.0 };
    let mut cmd = Command::hold(Pose::identity());
    p.start(&ctx)
        .and_then(|()| p.tick(&ctx, &mut cmd))
        .map_err(|e| format!("{EQUIVALENT_PRIMITIVE}: {e}"))?;
    if !matches!(cmd.feed_forward, FeedForward::Policy) {
        return Err(format!("{EQUIVALENT_PRIMITIVE} did not ask for the policy's feed-forward"));
    }
    let spec = EquivalentSpec {
        policy_tree: tree.display().to_string(),
        primitive: EQUIVALENT_PRIMITIVE.to_string(),
        params: serde_json::from_str(&params.to_json()).unwrap_or(serde_json::Value::Null),
        stiffness: std::array::from_fn(|i| cmd.stiffness[(i, i)]),
        damping: std::array::from_fn(|i| cmd.damping[(i, i)]),
        labels_from: None,
    };
    Ok(EquivalentReference { spec, primitive: EQUIVALENT_PRIMITIVE.to_string(), params })
}

/// The expert tree that labels trials the task's own tree drives (`collect --labels-from
/// TREE`, DAgger): each worker builds its own instance of `def`.
#[derive(Clone, Debug)]
pub struct LabelTreeSpec {
    /// The tree file, as given.
    pub path: PathBuf,
    /// Its definition (subtrees inlined, parameters checked).
    pub def: TreeDef,
}

/// Reads the label tree `tree` (with the task's `vars`) and refuses one that runs the policy:
/// its command must be the expert's own, feed-forward included.
pub fn label_tree(
    tree: &Path,
    registry: &Registry,
    vars: &std::collections::BTreeMap<String, f64>,
) -> std::result::Result<LabelTreeSpec, String> {
    let (engine, def) = load_checked(tree, registry, vars)?;
    if let Some(p) = def.nodes.iter().find_map(|n| match &n.kind {
        NodeKind::Action { primitive, .. }
            if registry.primitive(primitive).is_some_and(|f| f.runs_policy()) =>
        {
            Some(primitive.clone())
        }
        _ => None,
    }) {
        return Err(format!(
            "{}: its action `{p}` runs the policy; a label tree must be an expert's, whose primitives \
             command their own feed-forward",
            tree.display()
        ));
    }
    TreeRuntime::build(def.clone(), registry, &engine).map_err(|d| d.to_string())?;
    Ok(LabelTreeSpec { path: tree.to_path_buf(), def })
}

/// How to collect.
#[derive(Clone, Debug)]
pub struct CollectOptions {
    /// Episodes the dataset should hold at the end (those already there count).
    pub episodes: u64,
    /// Worker threads, each with its own executor (at least 1).
    pub jobs: usize,
    /// The task string (default: the task's `name`, else the file name without extension).
    pub task_label: Option<String>,
    /// Close a data file past this size [MiB].
    pub data_file_size_mb: f64,
    /// Record the `action.equivalent` column against this reference.
    pub equivalent: Option<EquivalentReference>,
    /// Add this random wrench to the executed command (the labels stay undisturbed).
    pub disturbance: Option<DisturbanceSpec>,
    /// Label the equivalent action with this tree's command, not the executed one (needs
    /// `equivalent`).
    pub label_tree: Option<LabelTreeSpec>,
}

impl Default for CollectOptions {
    fn default() -> Self {
        Self {
            episodes: 1,
            jobs: 1,
            task_label: None,
            data_file_size_mb: DATA_FILE_SIZE_MB,
            equivalent: None,
            disturbance: None,
            label_tree: None,
        }
    }
}

/// Where a collection stands, after each episode written.
#[derive(Clone, Debug)]
pub struct Progress {
    /// Episodes in the dataset now (resumed ones included).
    pub stored: u64,
    /// Episodes the dataset will hold at the end.
    pub target: u64,
    /// Episodes found already stored when the collection started.
    pub resumed: u64,
    /// Successful episodes in the dataset now.
    pub successes: u64,
    /// Wall time since the start [s].
    pub elapsed_s: f64,
    /// Episodes written per second of wall time in this run.
    pub episodes_per_s: f64,
    /// The episode just written.
    pub last: EpisodeRecord,
}

impl Progress {
    /// Success rate of the stored episodes (0 when none).
    pub fn success_rate(&self) -> f64 {
        if self.stored == 0 { 0.0 } else { self.successes as f64 / self.stored as f64 }
    }
}

/// The result of [`collect`].
#[derive(Clone, Debug)]
pub struct CollectSummary {
    /// The dataset folder.
    pub out_dir: PathBuf,
    /// Totals of the finished dataset.
    pub totals: DatasetTotals,
    /// What reopening the folder found.
    pub resume: ResumeInfo,
    /// Episodes recorded in this run.
    pub recorded: u64,
    /// Whether the progress callback stopped the collection early.
    pub stopped: bool,
    /// Wall time [s].
    pub wall_s: f64,
    /// Robot (simulated) time recorded in this run [s].
    pub robot_s: f64,
}

fn fnv1a(bytes: &[u8], mut h: u64) -> u64 {
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// The dataset identity of a task: its task string, driver, base seed and a hash of its
/// settings (the task with overrides applied, less `trials`, `record` and `description`, and the
/// tree file's text).
pub fn identity_for(task: &LoadedTask, task_label: Option<&str>) -> DatasetIdentity {
    let label = task_label.map(str::to_string).or_else(|| task.spec.name.clone()).unwrap_or_else(|| {
        task.path.file_stem().map_or_else(|| "task".to_string(), |s| s.to_string_lossy().into_owned())
    });
    let mut spec = task.spec.clone();
    spec.trials = 0;
    spec.record = Default::default();
    spec.description = None;
    let mut h = fnv1a(serde_json::to_string(&spec).unwrap_or_default().as_bytes(), 0xcbf2_9ce4_8422_2325);
    let tree_file = tacdiff_core::tree::load::relative(&task.path, &task.spec.tree);
    if let Ok(text) = std::fs::read(&tree_file) {
        h = fnv1a(&text, h);
    }
    DatasetIdentity {
        task: label,
        robot_type: task.spec.driver.plugin.clone(),
        fps: FPS,
        base_seed: task.spec.seed,
        fingerprint: format!("{h:016x}"),
        equivalent: None,
        disturbance: None,
        schema_version: crate::schema::SCHEMA_VERSION,
    }
}

enum Msg {
    Done { k: u64, outcome: Box<TrialOutcome>, trace: Trace },
    Failed(String),
}

/// Hands `collect`'s trials from the runner's workers to the writing thread, in any order.
struct CollectSink<'a> {
    tx: mpsc::Sender<Msg>,
    first: u64,
    base_seed: u64,
    stop: &'a AtomicBool,
    equivalent: Option<&'a EquivalentReference>,
    disturbance: Option<&'a DisturbanceSpec>,
    label_tree: Option<&'a LabelTreeSpec>,
}

impl TrialSink for CollectSink<'_> {
    fn prepare(&self, exec: &mut Executor, registry: &Registry) -> std::result::Result<(), PluginError> {
        if let Some(d) = self.disturbance {
            exec.set_disturbance(d.clone());
        }
        let Some(eq) = self.equivalent else { return Ok(()) };
        let factory = registry.primitive(&eq.primitive).ok_or_else(|| {
            PluginError::failed(format!("equivalent reference: no primitive `{}`", eq.primitive))
        })?;
        let reference = factory
            .create(&eq.params)
            .map_err(|e| PluginError::with_context(format!("equivalent reference: {}", eq.primitive), e))?;
        exec.set_equivalent_reference(reference);
        if let Some(l) = self.label_tree {
            let engine = ScriptEngine::new(exec.signals().clone(), ScriptLimits::default());
            let tree = TreeRuntime::build(l.def.clone(), registry, &engine)
                .map_err(|d| PluginError::failed(format!("label tree {}: {d}", l.path.display())))?;
            exec.set_label_tree(tree);
        }
        Ok(())
    }

    fn finished(&self, job: usize, outcome: TrialOutcome, exec: &Executor) -> ControlFlow<()> {
        let k = self.first + job as u64;
        let msg = Msg::Done { k, outcome: Box::new(outcome), trace: exec.trace().clone() };
        if self.tx.send(msg).is_err() || self.stop.load(Ordering::Relaxed) {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }

    fn failed(&self, e: TrialError) -> ControlFlow<()> {
        let k = self.first + e.job as u64;
        let seed = self.base_seed.wrapping_add(k);
        let _ = self.tx.send(Msg::Failed(format!("episode {k} (seed {seed}): {}", e.message)));
        ControlFlow::Break(())
    }
}

/// Records expert demonstrations of `task` into the LeRobot dataset at `out_dir` until it holds
/// `options.episodes` episodes. Episode k runs from seed `task.spec.seed + k` on one of
/// `options.jobs` workers, each with its own registry (from `registry_factory`, plus the task's
/// plugin libraries) and executor (trace on). Episodes are written in order as they finish,
/// failures kept and marked. A folder holding part of the same dataset is continued.
///
/// `progress` is called on the calling thread after each episode is written; returning
/// `ControlFlow::Break(())` stops the collection (the episodes written so far make a complete
/// dataset).
pub fn collect<F>(
    task: &LoadedTask,
    registry_factory: F,
    out_dir: &Path,
    options: &CollectOptions,
    progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
) -> Result<CollectSummary>
where
    F: Fn() -> Registry + Sync,
{
    let started = Instant::now();
    let mut identity = identity_for(task, options.task_label.as_deref());
    if options.label_tree.is_some() && options.equivalent.is_none() {
        return Err(RecorderError::Task {
            path: task.path.clone(),
            message: "a label tree labels the `action.equivalent` column: it needs an equivalent reference \
                      (--equivalent-for)"
                .into(),
        });
    }
    identity.equivalent = options.equivalent.as_ref().map(|e| {
        let mut spec = e.spec.clone();
        spec.labels_from = options.label_tree.as_ref().map(|l| l.path.display().to_string());
        spec
    });
    identity.disturbance = options.disturbance.clone();
    let meta = DatasetMeta { identity, data_file_size_mb: options.data_file_size_mb };
    let mut writer = LeRobotWriter::open(out_dir, meta)?;
    let resume = writer.resume_info().clone();
    let first = writer.next_episode();
    let target = options.episodes.max(first);
    let mut successes = writer.episodes().filter(|e| e.success).count() as u64;
    let stop = AtomicBool::new(false);
    let (tx, rx) = mpsc::channel::<Msg>();
    let base_seed = task.spec.seed;
    let task_error = |message: String| RecorderError::Task { path: task.path.clone(), message };

    let mut first_error: Option<RecorderError> = None;
    let mut recorded = 0u64;
    let mut robot_s = 0.0;
    let mut stopped = false;
    let trial_jobs: Vec<TrialJob> =
        (first..target).map(|k| TrialJob::plain(0, base_seed.wrapping_add(k))).collect();
    let sink = CollectSink {
        tx,
        first,
        base_seed,
        stop: &stop,
        equivalent: options.equivalent.as_ref(),
        disturbance: options.disturbance.as_ref(),
        label_tree: options.label_tree.as_ref(),
    };
    std::thread::scope(|s| {
        if first < target {
            let failures = sink.tx.clone();
            let sink = sink;
            let (jobs, factory) = (&trial_jobs, &registry_factory);
            s.spawn(move || {
                let registry: &(dyn Fn() -> Registry + Sync) = factory;
                if let Err(e) = run_trials(&[task], registry, jobs, options.jobs, true, &sink) {
                    let _ = failures.send(Msg::Failed(e.to_string()));
                }
            });
        } else {
            drop(sink);
        }
        // Write in episode order; finishes out of order wait in `pending`.
        let mut pending: BTreeMap<u64, (Box<TrialOutcome>, Trace)> = BTreeMap::new();
        for msg in rx {
            match msg {
                Msg::Failed(m) => {
                    stop.store(true, Ordering::Relaxed);
                    first_error.get_or_insert_with(|| task_error(m));
                }
                Msg::Done { k, outcome, trace } => {
                    pending.insert(k, (outcome, trace));
                }
            }
            while first_error.is_none() && !stopped {
                let k = writer.next_episode();
                let Some((outcome, trace)) = pending.remove(&k) else { break };
                let reason = outcome.reason.to_string();
                let input = EpisodeInput {
                    trace: &trace,
                    seed: outcome.seed,
                    success: outcome.success,
                    reason: &reason,
                    duration_s: outcome.time_s,
                };
                match writer.append_episode(&input) {
                    Ok(rec) => {
                        recorded += 1;
                        robot_s += outcome.time_s;
                        successes += u64::from(rec.success);
                        let elapsed_s = started.elapsed().as_secs_f64();
                        let p = Progress {
                            stored: writer.next_episode(),
                            target,
                            resumed: first,
                            successes,
                            elapsed_s,
                            episodes_per_s: if elapsed_s > 0.0 { recorded as f64 / elapsed_s } else { 0.0 },
                            last: rec,
                        };
                        if progress(&p).is_break() {
                            stopped = true;
                            stop.store(true, Ordering::Relaxed);
                        }
                    }
                    Err(e) => {
                        stop.store(true, Ordering::Relaxed);
                        first_error = Some(e);
                    }
                }
            }
        }
    });
    if let Some(e) = first_error {
        // The episodes written so far stay staged; a rerun continues after them.
        return Err(e);
    }
    let totals = writer.finish()?;
    Ok(CollectSummary {
        out_dir: out_dir.to_path_buf(),
        totals,
        resume,
        recorded,
        stopped,
        wall_s: started.elapsed().as_secs_f64(),
        robot_s,
    })
}
