//! `tacdiff validate`.

use super::report;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use tacdiff_core::diag::{Diagnostic, Diagnostics, file_error};
use tacdiff_core::params::ExprContext;
use tacdiff_core::script::{ScriptEngine, ScriptLimits, Signals};
use tacdiff_core::task::{LoadOptions, load_task_with_options};
use tacdiff_core::tree::{TreeRuntime, load_tree};

/// Whether a YAML file is a tree (has a top-level `root`) rather than a task.
pub fn is_tree_file(path: &Path) -> bool {
    tacdiff_core::files::read_text(path)
        .ok()
        .and_then(|t| serde_yaml::from_str::<serde_yaml::Value>(&t).ok())
        .and_then(|v| v.as_mapping().map(|m| m.contains_key("root")))
        .unwrap_or(false)
}

/// Checks one tree file on its own (parameter expressions are compiled, not evaluated).
pub fn check_tree(
    path: &Path,
    registry: &tacdiff_core::plugin::Registry,
) -> Result<tacdiff_core::tree::TreeDef, Diagnostics> {
    let engine = ScriptEngine::new(Arc::new(Signals::default()), ScriptLimits::default());
    let def = load_tree(path, registry, &ExprContext { engine: &engine, vars: None })?;
    TreeRuntime::build(def.clone(), registry, &engine)?;
    Ok(def)
}

/// The object file parsed and its geometry validated, as the MuJoCo driver does when `run`
/// builds it (without compiling the scene).
fn check_object(task: &tacdiff_core::task::LoadedTask) -> Result<(), Diagnostics> {
    match &task.object_file {
        Some(o) if task.spec.driver.plugin == "mujoco" => {
            tacdiff_driver_mujoco::ObjectSpec::from_file(o).map(|_| ()).map_err(|e| {
                let d = tacdiff_core::diag::Diagnostic {
                    file: PathBuf::from(&e.file),
                    line: e.line.unwrap_or(1),
                    col: e.column.unwrap_or(1),
                    message: match &e.field {
                        Some(f) => format!("field `{f}`: {}", e.message),
                        None => e.message.clone(),
                    },
                };
                d.into()
            })
        }
        _ => Ok(()),
    }
}

/// The model file a built-in policy backend names (`policy.params.model`) exists and its header
/// loads, as the backend's constructor checks it when `run` builds the policy (without building
/// it): safetensors weights with their config and shapes, ONNX graphs a readable file.
fn check_model(task: &tacdiff_core::task::LoadedTask) -> Result<(), Diagnostics> {
    let (Some(policy), Some(params)) = (&task.spec.policy, &task.policy_params) else {
        return Ok(());
    };
    if !["native", "onnx", "torch"].contains(&policy.backend.as_str()) {
        return Ok(());
    }
    // The three backends declare `model` alike (a path); this reads it without their constants.
    let Some(tacdiff_core::params::ParamValue::Text(model)) = params.value("model") else {
        return Ok(());
    };
    if model.is_empty() {
        return Ok(());
    }
    let path = Path::new(model);
    let at = |message: String| -> Diagnostics {
        let text = tacdiff_core::files::read_text(&task.path).unwrap_or_default();
        let map = tacdiff_core::diag::SourceMap::new(&task.path, &text);
        map.error("policy.params.model", message).into()
    };
    if let Err(e) = tacdiff_core::files::check_regular(path, tacdiff_core::files::MODEL_FILE_MAX_BYTES) {
        return Err(at(if e.not_found {
            format!("model file {} not found", path.display())
        } else {
            format!("model file {}: {e}", path.display())
        }));
    }
    match path.extension().and_then(|e| e.to_str()) {
        Some("onnx") if policy.backend == "onnx" => std::fs::File::open(path)
            .map(|_| ())
            .map_err(|e| at(format!("model file {}: {e}", path.display()))),
        _ => {
            let cfg = tacdiff_diffusion_model::check_model_file(path)
                .map_err(|e| at(format!("model {}: {e}", path.display())))?;
            // What the native backend refuses when it is built.
            let fed = cfg.layout_obs_dim();
            if policy.backend == "native" && (cfg.n_obs != 2 || cfg.obs_dim != fed) {
                return Err(at(format!(
                    "model {}: input width {} ({} x {}), the policy feeds {} ({fed} x 2)",
                    path.display(),
                    cfg.input_width(),
                    cfg.obs_dim,
                    cfg.n_obs,
                    2 * fed
                )));
            }
            if policy.backend != "native" && cfg.has_extra_inputs() {
                return Err(at(format!(
                    "model {}: takes the clock or the pose, or drops the internal wrench (model.json); \
                     only the native backend feeds those inputs, not `{}`",
                    path.display(),
                    policy.backend
                )));
            }
            if policy.backend == "native" && cfg.action_dim != 6 {
                return Err(at(format!(
                    "model {}: action width {}, the policy needs 6",
                    path.display(),
                    cfg.action_dim
                )));
            }
            Ok(())
        }
    }
}

/// Checks one task: everything `run` checks before the first tick, without building the plugins.
/// Returns what was left unchecked (warnings).
fn check_task(
    path: &Path,
    registry: &mut tacdiff_core::plugin::Registry,
    options: &LoadOptions,
) -> Result<Vec<Diagnostic>, Diagnostics> {
    let task = load_task_with_options(path, &[], registry, options)?;
    let mut d = Diagnostics::default();
    for check in [check_object(&task), check_model(&task)] {
        if let Err(e) = check {
            d.extend(e);
        }
    }
    d.into_result()?;
    Ok(task.warnings)
}

/// `tacdiff validate FILES [--load-plugins]`.
pub fn run(files: &[PathBuf], load_plugins: bool) -> ExitCode {
    let (mut registry, options) = if load_plugins {
        let (registry, errors) = crate::registry::registry();
        for e in errors {
            eprintln!("warning: {e}");
        }
        (registry, LoadOptions::default())
    } else {
        // Nothing external is opened: a library's initialisers are its own code.
        let unloaded = tacdiff_core::plugin::discoverable();
        (crate::registry::builtin(), LoadOptions { load_plugins: false, unloaded_libraries: unloaded })
    };
    let mut all = Diagnostics::default();
    for f in files {
        let result = if !f.exists() {
            Err(file_error(f, "no such file").into())
        } else if is_tree_file(f) {
            check_tree(f, &registry).map(|_| Vec::new())
        } else {
            check_task(f, &mut registry, &options)
        };
        match result {
            Ok(warnings) if warnings.is_empty() => println!("{}: ok", f.display()),
            Ok(warnings) => {
                for w in &warnings {
                    eprintln!("{}:{}:{}: warning: {}", w.file.display(), w.line, w.col, w.message);
                }
                let n = warnings.len();
                println!("{}: ok ({n} warning{})", f.display(), if n == 1 { "" } else { "s" });
            }
            Err(d) => all.extend(d),
        }
    }
    if all.is_empty() { ExitCode::SUCCESS } else { report(&all) }
}
