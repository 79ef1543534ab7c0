//! `tacdiff validate`.

use super::report;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use tacdiff_core::diag::{Diagnostics, file_error};
use tacdiff_core::params::ExprContext;
use tacdiff_core::script::{ScriptEngine, ScriptLimits, Signals};
use tacdiff_core::task::load_task;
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

pub fn run(files: &[PathBuf]) -> ExitCode {
    let (mut registry, _) = crate::registry::registry();
    let mut all = Diagnostics::default();
    for f in files {
        let result = if !f.exists() {
            Err(file_error(f, "no such file").into())
        } else if is_tree_file(f) {
            check_tree(f, &registry).map(|_| ())
        } else {
            load_task(f, &[], &mut registry).and_then(|t| check_object(&t))
        };
        match result {
            Ok(()) => println!("{}: ok", f.display()),
            Err(d) => all.extend(d),
        }
    }
    if all.is_empty() { ExitCode::SUCCESS } else { report(&all) }
}
