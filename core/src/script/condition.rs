//! A tree condition: a Rhai expression returning a bool, checked each time its leaf is ticked.

use super::{ScriptEngine, ScriptError, ScriptOrigin};
use rhai::{AST, Scope};

/// A compiled condition.
pub struct Condition {
    engine: ScriptEngine,
    ast: AST,
    origin: ScriptOrigin,
    source: String,
}

impl Condition {
    /// Compiles `source` once.
    pub fn compile(engine: &ScriptEngine, source: &str, origin: ScriptOrigin) -> Result<Self, ScriptError> {
        let ast = engine
            .engine()
            .compile_expression(source)
            .map_err(|e| origin.error(e.position(), format!("condition `{source}`: {}", e.0)))?;
        Ok(Self { engine: engine.clone(), ast, origin, source: source.to_string() })
    }

    /// The expression text.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// Evaluates it.
    pub fn check(&self) -> Result<bool, ScriptError> {
        let mut scope = Scope::new();
        let v = self
            .engine
            .engine()
            .eval_ast_with_scope::<rhai::Dynamic>(&mut scope, &self.ast)
            .map_err(|e| self.origin.eval_error(&e))?;
        v.as_bool().map_err(|t| {
            self.origin
                .error(rhai::Position::NONE, format!("condition `{}` returned {t}, not a bool", self.source))
        })
    }
}
