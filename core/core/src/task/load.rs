//! Loading a task: the file, `--set` overrides, every plugin's parameters, the tree. All problems
//! are collected and reported as `FILE:LINE:COL: message` lines.

use super::spec::TaskSpec;
use crate::diag::{Diagnostic, Diagnostics, SourceMap, file_error, yaml_error};
use crate::driver::DriverContext;
use crate::executor::{Executor, ExecutorConfig, PolicyTiming};
use crate::files::relative;
use crate::params::{ExprContext, Params, params_from_yaml};
use crate::plugin::{PluginKind, Registry, create_checked};
use crate::script::{Condition, ScriptEngine, ScriptLimits, ScriptOrigin, Signals};
use crate::spatial::Pose;
use crate::tree::load::NodeKind;
use crate::tree::{TreeDef, TreeRuntime, load_tree};
use nalgebra::{Translation3, UnitQuaternion};
use serde_yaml::Value;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One `--set key=value` from the command line.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    /// Dotted key path (`policy.rate_hz`, `driver.params.noise_n`, `hole.position_m.0`).
    pub key: String,
    /// YAML value text.
    pub value: String,
}

/// A `--set` argument that is not `KEY=VALUE`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("`{0}`: expected KEY=VALUE, for example `policy.rate_hz=141.8`")]
pub struct OverrideError(pub String);

impl Override {
    /// Parses `key=value`.
    pub fn parse(s: &str) -> Result<Self, OverrideError> {
        match s.split_once('=') {
            Some((k, v)) if !k.trim().is_empty() => {
                Ok(Self { key: k.trim().to_string(), value: v.to_string() })
            }
            _ => Err(OverrideError(s.to_string())),
        }
    }
}

/// A task, checked and ready to build executors from.
#[derive(Clone)]
pub struct LoadedTask {
    /// The task file.
    pub path: PathBuf,
    /// Its contents, overrides applied.
    pub spec: TaskSpec,
    /// Driver parameters.
    pub driver_params: Params,
    /// Filter parameters.
    pub filter_params: Params,
    /// Policy parameters, when the task names a policy.
    pub policy_params: Option<Params>,
    /// The tree.
    pub tree: TreeDef,
    /// The object file, resolved.
    pub object_file: Option<PathBuf>,
    /// The nominal hole frame.
    pub hole: Pose,
    /// Position of the success condition, when there is one.
    success_origin: Option<ScriptOrigin>,
    /// What was not checked (plugins only an unloaded library could provide): empty unless
    /// [`LoadOptions::load_plugins`] was off.
    pub warnings: Vec<Diagnostic>,
}

/// How [`load_task_with_options`] treats external plugin libraries.
#[derive(Clone, Debug)]
pub struct LoadOptions {
    /// Load the task's `plugins:` libraries (which runs their initialisers). Off, each library is
    /// only checked to be a regular file, and a filter or policy name no built-in has is a
    /// warning, not an error, when some library was left unloaded (its parameters unchecked).
    pub load_plugins: bool,
    /// Libraries from elsewhere (`TACDIFF_PLUGIN_PATH`) that were found but not loaded.
    pub unloaded_libraries: Vec<PathBuf>,
}

impl Default for LoadOptions {
    /// What `run` does: load every library.
    fn default() -> Self {
        Self { load_plugins: true, unloaded_libraries: Vec::new() }
    }
}

/// The warning for a plugin name left unchecked.
pub const NOT_CHECKED: &str = "not checked (external plugin; pass --load-plugins)";

fn cli_error(index: usize, message: String) -> Diagnostic {
    Diagnostic { file: PathBuf::from("<command line>"), line: 1, col: index + 1, message }
}

fn apply_override(root: &mut Value, o: &Override) -> Result<(), String> {
    let mut cur = root;
    let parts: Vec<&str> = o.key.split('.').collect();
    for (i, part) in parts.iter().enumerate() {
        let last = i + 1 == parts.len();
        cur = match cur {
            Value::Sequence(seq) => {
                let idx: usize =
                    part.parse().map_err(|_| format!("`{part}` in `{}` must be a list index", o.key))?;
                let len = seq.len();
                seq.get_mut(idx)
                    .ok_or_else(|| format!("index {idx} in `{}` is past the list's {len} entries", o.key))?
            }
            Value::Mapping(m) => {
                let k = Value::String((*part).to_string());
                if !m.contains_key(&k) {
                    m.insert(k.clone(), if last { Value::Null } else { Value::Mapping(Default::default()) });
                }
                m.get_mut(&k).ok_or_else(|| format!("cannot set `{}`", o.key))?
            }
            Value::Null if !last => {
                *cur = Value::Mapping(Default::default());
                match cur {
                    Value::Mapping(m) => {
                        m.insert(Value::String((*part).to_string()), Value::Null);
                        m.get_mut((*part).to_string().as_str())
                            .ok_or_else(|| format!("cannot set `{}`", o.key))?
                    }
                    _ => return Err(format!("cannot set `{}`", o.key)),
                }
            }
            _ => {
                return Err(format!("`{}`: `{part}` is inside a value that is not a mapping or list", o.key));
            }
        };
    }
    *cur = serde_yaml::from_str(&o.value).unwrap_or_else(|_| Value::String(o.value.clone()));
    Ok(())
}

fn finite_positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

/// Longest trial a task may ask for [s]: ten minutes of robot time (a trace of it is about
/// 600,000 rows).
pub const MAX_TIME_LIMIT_S: f64 = 600.0;

/// Deepest insertion a task may require for success [m].
pub const MAX_SUCCESS_DEPTH_M: f64 = 0.5;

/// Reads and checks a task. External plugin libraries it lists are loaded into `registry`.
pub fn load_task(
    path: &Path,
    overrides: &[Override],
    registry: &mut Registry,
) -> Result<LoadedTask, Diagnostics> {
    load_task_with_options(path, overrides, registry, &LoadOptions::default())
}

/// [`load_task`], with control over external libraries.
pub fn load_task_with_options(
    path: &Path,
    overrides: &[Override],
    registry: &mut Registry,
    options: &LoadOptions,
) -> Result<LoadedTask, Diagnostics> {
    let text = crate::files::read_text(path).map_err(|e| {
        file_error(path, if e.not_found { e.message } else { format!("cannot read task file: {e}") })
    })?;
    let mut spec: TaskSpec = serde_yaml::from_str(&text).map_err(|e| yaml_error(path, &e))?;
    if !overrides.is_empty() {
        // Start from the parsed task, defaults filled in, so `--set filter.params.alpha=0.5` works
        // on a task that names no filter.
        let mut value: Value = serde_yaml::to_value(&spec).map_err(|e| file_error(path, e.to_string()))?;
        for (i, o) in overrides.iter().enumerate() {
            apply_override(&mut value, o)
                .map_err(|m| cli_error(i, format!("--set {}={}: {m}", o.key, o.value)))?;
        }
        spec = serde_yaml::from_value(value).map_err(|e| cli_error(0, format!("after --set: {e}")))?;
    }
    let map = Arc::new(SourceMap::new(path, &text));
    let mut diags = Diagnostics::default();

    let mut warnings = Vec::new();
    for (i, lib) in spec.plugins.iter().enumerate() {
        let p = relative(path, lib);
        let result = if options.load_plugins {
            registry.load(&p).map(|_| ())
        } else {
            // Not opened: a library's initialisers are its own code.
            crate::files::check_regular(&p, u64::MAX).map(|_| ()).map_err(|e| {
                crate::plugin::PluginError::Load { path: p.display().to_string(), reason: e.message }
            })
        };
        if let Err(e) = result {
            diags.push(map.error(&format!("plugins[{i}]"), e.to_string()));
        }
    }
    let unchecked_libraries =
        !options.load_plugins && (!spec.plugins.is_empty() || !options.unloaded_libraries.is_empty());

    // Scalars of the task itself.
    if !finite_positive(spec.time_limit_s) {
        diags.push(map.error(
            "time_limit_s",
            format!("time_limit_s must be a positive number of seconds, got {}", spec.time_limit_s),
        ));
    } else if spec.time_limit_s > MAX_TIME_LIMIT_S {
        diags.push(map.error(
            "time_limit_s",
            format!(
                "time_limit_s must be at most {MAX_TIME_LIMIT_S} s (ten minutes), got {}",
                spec.time_limit_s
            ),
        ));
    }
    let depth = spec.success.depth_m;
    if !(depth.is_finite() && depth > 0.0 && depth <= MAX_SUCCESS_DEPTH_M) {
        diags.push(map.error(
            "success.depth_m",
            format!("success.depth_m must be a depth in metres in (0, {MAX_SUCCESS_DEPTH_M}], got {depth:?}"),
        ));
    }
    if spec.success.tolerance.iter().any(|t| !(t.is_finite() && *t >= 0.0)) {
        diags.push(map.error(
            "success.tolerance",
            "success.tolerance must be six finite, non-negative values (m x3, rad x3)",
        ));
    }
    if spec.hole.position_m.iter().chain(spec.hole.rpy_rad.iter()).any(|v| !v.is_finite()) {
        diags.push(map.error("hole", "hole.position_m and hole.rpy_rad must be finite"));
    }
    if let Some(r) = spec.policy.as_ref().and_then(|p| p.rate_hz)
        && !finite_positive(r)
    {
        diags.push(
            map.error("policy.rate_hz", format!("policy.rate_hz must be a positive rate in Hz, got {r}")),
        );
    }

    for problem in spec.safety.problems() {
        diags.push(map.error(&format!("safety.{}", problem.field), problem.message));
    }
    for (i, f) in spec.faults.iter().enumerate() {
        if let Some(m) = f.problem() {
            diags.push(map.error(&format!("faults[{i}]"), format!("faults[{i}]: {m}")));
        }
    }

    let engine = ScriptEngine::new(Arc::new(Signals::default()), ScriptLimits::default());
    let expr = ExprContext { engine: &engine, vars: Some(&spec.vars) };
    let mut plugin_params =
        |kind: PluginKind, name: &str, params: &serde_yaml::Mapping, key: &str| -> Option<Params> {
            let Some(specs) = registry.params(kind, name) else {
                let field = if kind == PluginKind::Policy { "backend" } else { "plugin" };
                if unchecked_libraries
                    && matches!(kind, PluginKind::Filter | PluginKind::Policy | PluginKind::Driver)
                {
                    warnings.push(map.error(
                        &format!("{key}.{field}"),
                        format!("{} plugin `{name}`: {NOT_CHECKED}", kind.as_str()),
                    ));
                    return Some(Params::default());
                }
                let known = registry.names(kind).join(", ");
                diags.push(map.error(
                    &format!("{key}.{field}"),
                    format!("unknown {} plugin `{name}`; expected one of: {known}", kind.as_str()),
                ));
                return None;
            };
            let open = match kind {
                PluginKind::Filter => registry.filter(name).is_some_and(|f| f.open_params()),
                PluginKind::Policy => registry.policy(name).is_some_and(|f| f.open_params()),
                _ => false,
            };
            let owner = format!("{} `{name}`", kind.as_str());
            match params_from_yaml(specs, open, params, &map, &format!("{key}.params"), &owner, &expr) {
                Ok(p) => Some(p),
                Err(d) => {
                    diags.extend(d);
                    None
                }
            }
        };
    let driver_params = plugin_params(PluginKind::Driver, &spec.driver.plugin, &spec.driver.params, "driver");
    let filter_params = plugin_params(PluginKind::Filter, &spec.filter.plugin, &spec.filter.params, "filter");
    let policy_params = match &spec.policy {
        Some(p) => plugin_params(PluginKind::Policy, &p.backend, &p.params, "policy").map(Some),
        None => Some(None),
    };

    let object_file = spec.object.as_ref().map(|o| relative(path, o));
    if let Some(o) = &object_file
        && let Err(e) = crate::files::check_regular(o, crate::files::TEXT_FILE_MAX_BYTES)
    {
        let msg = if e.not_found {
            format!("object file {} not found", o.display())
        } else {
            format!("object file {}: {e}", o.display())
        };
        diags.push(map.error("object", msg));
    }
    let success_origin = spec.success.condition.as_ref().and_then(|src| {
        let (line, col) = map.position("success.condition");
        let origin = ScriptOrigin { file: path.to_path_buf(), line, col: col + "condition: ".len() };
        match Condition::compile(&engine, src, origin.clone()) {
            Ok(_) => Some(origin),
            Err(e) => {
                diags.push(e.into());
                None
            }
        }
    });

    let tree_file = relative(path, &spec.tree);
    let tree_check = crate::files::check_regular(&tree_file, crate::files::TEXT_FILE_MAX_BYTES);
    let tree = if tree_check.is_ok() {
        match load_tree(&tree_file, registry, &expr) {
            Ok(def) => {
                // Instantiate once so that primitive-level checks run now, not mid-trial.
                if let Err(d) = TreeRuntime::build(def.clone(), registry, &engine) {
                    diags.extend(d);
                }
                let runs_policy = def.nodes.iter().any(|n| match &n.kind {
                    NodeKind::Action { primitive, .. } => {
                        registry.primitive(primitive).is_some_and(|f| f.runs_policy())
                    }
                    _ => false,
                });
                if !runs_policy {
                    // A policy or filter the tree never reaches does nothing: say so, as the
                    // user may have meant another tree.
                    for key in ["policy", "filter"].into_iter().filter(|k| map.has(k)) {
                        warnings.push(map.error(
                            key,
                            format!(
                                "`{key}` is never used: no action of the tree {} runs the policy \
                                 (such as policy_insert), so neither the policy nor its filter acts",
                                tree_file.display()
                            ),
                        ));
                    }
                }
                Some(def)
            }
            Err(d) => {
                diags.extend(d);
                None
            }
        }
    } else {
        let msg = match tree_check {
            Err(e) if !e.not_found => format!("tree file {}: {e}", tree_file.display()),
            _ => format!("tree file {} not found", tree_file.display()),
        };
        diags.push(map.error("tree", msg));
        None
    };
    diags.into_result()?;
    let (Some(driver_params), Some(filter_params), Some(policy_params), Some(tree)) =
        (driver_params, filter_params, policy_params, tree)
    else {
        return Err(file_error(path, "task could not be loaded").into());
    };
    let [r, p, y] = spec.hole.rpy_rad;
    let hole = Pose::from_parts(
        Translation3::from(nalgebra::Vector3::from(spec.hole.position_m)),
        UnitQuaternion::from_euler_angles(r, p, y),
    );
    Ok(LoadedTask {
        path: path.to_path_buf(),
        spec,
        driver_params,
        filter_params,
        policy_params,
        tree,
        object_file,
        hole,
        success_origin,
        warnings,
    })
}

impl LoadedTask {
    /// Builds an executor with fresh plugin instances (one per parallel worker).
    pub fn build_executor(&self, registry: &Registry, record_trace: bool) -> Result<Executor, Diagnostics> {
        let at = |key: &str, msg: String| -> Diagnostics {
            let text = crate::files::read_text(&self.path).unwrap_or_default();
            SourceMap::new(&self.path, &text).error(key, msg).into()
        };
        let signals = Arc::new(Signals::default());
        let engine = ScriptEngine::new(signals.clone(), ScriptLimits::default());
        let tree = TreeRuntime::build(self.tree.clone(), registry, &engine)?;
        let ctx =
            DriverContext { object_file: self.object_file.clone(), hole: self.hole, seed: self.spec.seed };
        let driver_factory = registry
            .driver(&self.spec.driver.plugin)
            .ok_or_else(|| at("driver.plugin", "unknown driver".into()))?;
        let driver = create_checked(&self.driver_params, || driver_factory.create(&self.driver_params, &ctx))
            .map_err(|e| at("driver", format!("driver `{}`: {e}", self.spec.driver.plugin)))?;
        let filter_factory = registry
            .filter(&self.spec.filter.plugin)
            .ok_or_else(|| at("filter.plugin", "unknown filter".into()))?;
        let filter = create_checked(&self.filter_params, || filter_factory.create(&self.filter_params))
            .map_err(|e| at("filter", format!("filter `{}`: {e}", self.spec.filter.plugin)))?;
        let (policy, timing) = match (&self.spec.policy, &self.policy_params) {
            (Some(p), Some(params)) => {
                let f = registry
                    .policy(&p.backend)
                    .ok_or_else(|| at("policy.backend", "unknown policy".into()))?;
                let pol = create_checked(params, || f.create(params))
                    .map_err(|e| at("policy", format!("policy `{}`: {e}", p.backend)))?;
                (Some(pol), p.rate_hz.map_or(PolicyTiming::Measured, PolicyTiming::RateHz))
            }
            _ => (None, PolicyTiming::Measured),
        };
        let success_condition = match (&self.spec.success.condition, &self.success_origin) {
            (Some(src), Some(origin)) => Some(
                Condition::compile(&engine, src, origin.clone())
                    .map_err(|e| at("success.condition", e.message))?,
            ),
            _ => None,
        };
        let config = ExecutorConfig {
            time_limit_s: self.spec.time_limit_s,
            hole: self.hole,
            success: self.spec.success.clone(),
            policy_timing: timing,
            record_trace,
            budget_ns: 1_000_000,
            safety: self.spec.safety.clone(),
        };
        use crate::safety::inject::{Plugins, inject};
        let Plugins { driver, filter, policy } =
            inject(&self.spec.faults, Plugins { driver, filter, policy });
        Ok(Executor::new(driver, tree, filter, policy, success_condition, signals, config))
    }
}
