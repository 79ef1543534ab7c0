//! A tree condition: a Rhai expression returning a bool, checked each time its leaf is ticked.

use super::signals::{SignalVar, rewrite_calls};
use super::{ScriptEngine, ScriptError, ScriptOrigin};
use rhai::{AST, Scope};

/// A compiled condition.
///
/// Signal calls with constant arguments (`depth()`, `f_ext(2)`) are turned into variables of a
/// scope kept from check to check, so a check allocates nothing; Rhai would rebuild its
/// function-call cache on every evaluation otherwise (measured: one allocation per check).
pub struct Condition {
    engine: ScriptEngine,
    ast: AST,
    origin: ScriptOrigin,
    source: String,
    scope: Scope<'static>,
    vars: Vec<(String, SignalVar)>,
}

impl Condition {
    /// Compiles `source` once.
    pub fn compile(engine: &ScriptEngine, source: &str, origin: ScriptOrigin) -> Result<Self, ScriptError> {
        // Check the text as written first, so positions in errors match what the user typed.
        engine
            .engine()
            .compile_expression(source)
            .map_err(|e| origin.error(e.position(), format!("condition `{source}`: {}", e.0)))?;
        let (rewritten, used) = rewrite_calls(source);
        let ast = engine
            .engine()
            .compile_expression(&rewritten)
            .map_err(|e| origin.error(e.position(), format!("condition `{source}`: {}", e.0)))?;
        let mut scope = Scope::new();
        let mut vars = Vec::with_capacity(used.len());
        for (name, v) in used {
            scope.push(name.clone(), 0.0_f64);
            vars.push((name, v));
        }
        Ok(Self { engine: engine.clone(), ast, origin, source: source.to_string(), scope, vars })
    }

    /// The expression text.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// Evaluates it.
    pub fn check(&mut self) -> Result<bool, ScriptError> {
        let signals = self.engine.signals().clone();
        for (name, v) in &self.vars {
            if let Some(slot) = self.scope.get_value_mut::<f64>(name) {
                *slot = signals.read(*v);
            }
        }
        let v = self
            .engine
            .engine()
            .eval_ast_with_scope::<rhai::Dynamic>(&mut self.scope, &self.ast)
            .map_err(|e| self.origin.eval_error(&e))?;
        v.as_bool().map_err(|t| {
            self.origin
                .error(rhai::Position::NONE, format!("condition `{}` returned {t}, not a bool", self.source))
        })
    }
}
