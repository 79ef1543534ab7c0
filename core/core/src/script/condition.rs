//! A tree condition: a Rhai expression returning a bool, checked each time its leaf is ticked.

use super::signals::{SignalVar, rewrite_calls};
use super::{ScriptEngine, ScriptError, ScriptOrigin};
use rhai::{AST, ASTNode, Expr, Position, Scope};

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
        let written = engine
            .engine()
            .compile_expression(source)
            .map_err(|e| origin.error(e.position(), format!("condition `{source}`: {}", e.0)))?;
        // Rhai resolves calls and variables only when they are evaluated; check them now, so an
        // unknown function or `f_ext(9)` is reported when the tree is loaded, not mid-trial.
        check_names(engine, &written)
            .map_err(|(pos, m)| origin.error(pos, format!("condition `{source}`: {m}")))?;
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

/// Signal functions taking an index, with the number of values they index.
const INDEXED: &[(&str, usize)] = &[("f_ext", 6), ("f_in", 6), ("twist", 6), ("hole_pos", 3)];

/// Functions Rhai handles itself rather than through a registered function.
const KEYWORDS: &[&str] =
    &["type_of", "print", "debug", "Fn", "call", "curry", "is_def_var", "is_def_fn", "is_shared", "eval"];

fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}

/// Every function call of `ast` names a function the engine has with that many arguments, every
/// constant signal index is in range, and every variable is a signal.
fn check_names(engine: &ScriptEngine, ast: &AST) -> Result<(), (Position, String)> {
    let mut found: Option<(Position, String)> = None;
    ast.walk(&mut |path: &[ASTNode]| {
        let Some(ASTNode::Expr(e)) = path.last() else {
            return true;
        };
        let problem = match e {
            Expr::FnCall(f, pos) | Expr::MethodCall(f, pos)
                if f.op_token.is_none() && f.namespace.is_empty() =>
            {
                let method = matches!(e, Expr::MethodCall(..));
                let arity = f.args.len() + usize::from(method);
                let name = f.name.as_str();
                if KEYWORDS.contains(&name) || engine.has_fn(name, arity) {
                    INDEXED.iter().find(|(n, _)| *n == name && !method).and_then(|(_, len)| {
                        match f.args.first() {
                            Some(Expr::IntegerConstant(i, _)) if *i < 0 || *i as u64 >= *len as u64 => {
                                Some((*pos, format!("{name}({i}): index {i} out of range 0..{}", len - 1)))
                            }
                            _ => None,
                        }
                    })
                } else {
                    let what = if method { "method" } else { "function" };
                    let signals: Vec<&str> = super::SIGNAL_DOCS.iter().map(|(s, _)| *s).collect();
                    Some((
                        *pos,
                        format!(
                            "unknown {what} `{name}` with {arity} argument{}; signals are {}",
                            plural(arity),
                            signals.join(", ")
                        ),
                    ))
                }
            }
            Expr::Variable(v, _, pos) if v.2.is_empty() && super::signals::variable(&v.1).is_none() => {
                Some((*pos, format!("unknown variable `{}`; signals are called, as in `depth()`", v.1)))
            }
            _ => None,
        };
        match problem {
            Some(p) => {
                found = Some(p);
                false
            }
            None => true,
        }
    });
    found.map_or(Ok(()), Err)
}
