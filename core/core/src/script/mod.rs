//! Rhai scripting: tree conditions (`depth() > 0.028`), parameter expressions and the engine
//! that primitives written as scripts ([`crate::primitive::ScriptPrimitive`]) run on.
//!
//! Scripts are compiled once, when a tree is built. Every evaluation is bounded (operations, call
//! depth, string, array and map sizes, expression depth), so a runaway script stops its task with
//! an error naming the file and line instead of hanging the 1 kHz loop.

mod condition;
mod signals;

pub use condition::Condition;
pub use signals::{SIGNAL_DOCS, SignalValues, Signals};

use rhai::{Engine, EvalAltResult, Position};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use thiserror::Error;

/// Limits applied to every evaluation.
#[derive(Clone, Copy, Debug)]
pub struct ScriptLimits {
    /// Operations per evaluation (one condition check, one primitive tick).
    pub max_operations: u64,
    /// Function call depth.
    pub max_call_levels: usize,
    /// Bytes in one string.
    pub max_string_size: usize,
    /// Elements in one array.
    pub max_array_size: usize,
    /// Entries in one object map.
    pub max_map_size: usize,
    /// Nesting depth of expressions (global, inside functions).
    pub max_expr_depths: (usize, usize),
}

impl Default for ScriptLimits {
    fn default() -> Self {
        Self {
            max_operations: 50_000,
            max_call_levels: 16,
            max_string_size: 4096,
            max_array_size: 1024,
            max_map_size: 256,
            max_expr_depths: (64, 32),
        }
    }
}

/// A script failed to compile or to run.
#[derive(Clone, Debug, Error, PartialEq)]
#[error("{}:{}:{}: {message}", file.display(), line, col)]
pub struct ScriptError {
    /// The file holding the script (a tree file for inline conditions).
    pub file: PathBuf,
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub col: usize,
    /// What went wrong.
    pub message: String,
}

impl From<ScriptError> for crate::diag::Diagnostic {
    fn from(e: ScriptError) -> Self {
        Self { file: e.file, line: e.line, col: e.col, message: e.message }
    }
}

/// Where a piece of script text sits in its file, so Rhai's positions become file positions.
#[derive(Clone, Debug)]
pub struct ScriptOrigin {
    /// The file.
    pub file: PathBuf,
    /// Line of the script's first character.
    pub line: usize,
    /// Column of the script's first character.
    pub col: usize,
}

impl ScriptOrigin {
    /// A whole file.
    pub fn file(path: &Path) -> Self {
        Self { file: path.to_path_buf(), line: 1, col: 1 }
    }

    /// Turns a Rhai position into an error.
    pub fn error(&self, pos: Position, message: impl Into<String>) -> ScriptError {
        let (line, col) = match (pos.line(), pos.position()) {
            (Some(1), Some(c)) => (self.line, self.col + c - 1),
            (Some(l), Some(c)) => (self.line + l - 1, c),
            (Some(l), None) => (self.line + l - 1, 1),
            _ => (self.line, self.col),
        };
        ScriptError { file: self.file.clone(), line, col, message: message.into() }
    }

    /// Turns a Rhai runtime error into a script error at its position.
    pub fn eval_error(&self, err: &EvalAltResult) -> ScriptError {
        // Errors inside script functions come wrapped once per call level, positioned at the
        // call site; the innermost one knows where it happened.
        let mut err = err;
        let mut inside = None;
        while let EvalAltResult::ErrorInFunctionCall(name, _, inner, _) = err {
            inside.get_or_insert_with(|| name.clone());
            err = inner;
        }
        let mut msg = err.to_string();
        // Rhai appends " (line L, position P)"; the prefix already carries it.
        if let Some(i) = msg.rfind(" (line ") {
            msg.truncate(i);
        }
        if let Some(f) = inside {
            msg = format!("in fn {f}: {msg}");
        }
        self.error(err.position(), msg)
    }
}

/// The name and number of parameters of a Rhai signature, `name(a: i64, b: f64) -> f64`.
fn signature_arity(sig: &str) -> Option<(String, usize)> {
    let open = sig.find('(')?;
    let name = sig[..open].trim().to_string();
    let (mut depth, mut commas, mut any) = (0_i32, 0_usize, false);
    for c in sig[open + 1..].chars() {
        match c {
            '(' | '<' | '[' => depth += 1,
            ')' if depth == 0 => return Some((name, if any { commas + 1 } else { 0 })),
            ')' | '>' | ']' => depth -= 1,
            ',' if depth == 0 => commas += 1,
            c if !c.is_whitespace() => any = true,
            _ => {}
        }
    }
    None
}

/// The configured engine: limits and the signal functions, shared by every script of a task.
#[derive(Clone)]
pub struct ScriptEngine {
    engine: Arc<Engine>,
    signals: Arc<Signals>,
    functions: Arc<std::sync::OnceLock<std::collections::HashSet<(String, usize)>>>,
}

impl ScriptEngine {
    /// An engine reading `signals`, with `limits`.
    pub fn new(signals: Arc<Signals>, limits: ScriptLimits) -> Self {
        let mut engine = Engine::new();
        engine.set_max_operations(limits.max_operations);
        engine.set_max_call_levels(limits.max_call_levels);
        engine.set_max_string_size(limits.max_string_size);
        engine.set_max_array_size(limits.max_array_size);
        engine.set_max_map_size(limits.max_map_size);
        engine.set_max_expr_depths(limits.max_expr_depths.0, limits.max_expr_depths.1);
        // Scripts must not print to the terminal from the control loop.
        engine.on_print(|_| {});
        engine.on_debug(|_, _, _| {});
        signals::register(&mut engine, &signals);
        Self { engine: Arc::new(engine), signals, functions: Arc::default() }
    }

    /// Whether the engine has a function `name` taking `arity` arguments (of any types).
    pub fn has_fn(&self, name: &str, arity: usize) -> bool {
        let known = self.functions.get_or_init(|| {
            self.engine.gen_fn_signatures(true).iter().filter_map(|s| signature_arity(s)).collect()
        });
        known.contains(&(name.to_string(), arity))
    }

    /// The Rhai engine.
    pub fn engine(&self) -> &Engine {
        &self.engine
    }

    /// The signals scripts read.
    pub fn signals(&self) -> &Arc<Signals> {
        &self.signals
    }

    /// Evaluates a constant expression (a parameter written as `= 2 * push_n`) with the task's
    /// variables in scope.
    pub fn eval_constant(
        &self,
        expr: &str,
        vars: &std::collections::BTreeMap<String, f64>,
        origin: &ScriptOrigin,
    ) -> Result<rhai::Dynamic, ScriptError> {
        let ast =
            self.engine.compile_expression(expr).map_err(|e| origin.error(e.position(), e.to_string()))?;
        let mut scope = rhai::Scope::new();
        for (k, v) in vars {
            scope.push_constant(k.as_str(), *v);
        }
        self.engine.eval_ast_with_scope::<rhai::Dynamic>(&mut scope, &ast).map_err(|e| origin.eval_error(&e))
    }
}

#[cfg(test)]
mod tests;
