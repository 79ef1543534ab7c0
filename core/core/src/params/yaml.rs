//! Checking a YAML mapping of parameters against [`ParamSpec`]s, with positions.

use super::{ParamKind, ParamSpec, ParamValue, Params};
use crate::diag::{Diagnostics, SourceMap};
use crate::script::{ScriptEngine, ScriptOrigin};
use serde_yaml::{Mapping, Value};
use std::collections::BTreeMap;

/// What `= expr` parameter values are evaluated with.
#[derive(Clone)]
pub struct ExprContext<'a> {
    /// The engine.
    pub engine: &'a ScriptEngine,
    /// The task's variables; `None` when a file is validated on its own (expressions are then
    /// only compiled).
    pub vars: Option<&'a BTreeMap<String, f64>>,
}

fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        _ => None,
    }
}

fn describe(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a bool",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Sequence(_) => "a list",
        Value::Mapping(_) => "a mapping",
        Value::Tagged(_) => "a tagged value",
    }
}

/// Converts a Rhai result to YAML so it goes through the same checks as a literal.
fn dynamic_to_value(d: &rhai::Dynamic) -> Option<Value> {
    if let Ok(f) = d.as_float() {
        return Some(Value::from(f));
    }
    if let Ok(i) = d.as_int() {
        return Some(Value::from(i));
    }
    if let Ok(b) = d.as_bool() {
        return Some(Value::Bool(b));
    }
    if let Some(a) = d.clone().try_cast::<rhai::Array>() {
        return a.iter().map(dynamic_to_value).collect::<Option<Vec<_>>>().map(Value::Sequence);
    }
    d.clone().into_string().ok().map(Value::String)
}

/// Checks `mapping` (at `path` in `map`'s file) against `specs` and fills in defaults.
///
/// `owner` names the plugin in messages (`primitive \`contact\``). With `open`, names outside
/// `specs` pass through with their natural types (external plugins declare no parameters).
pub fn params_from_yaml(
    specs: &[ParamSpec],
    open: bool,
    mapping: &Mapping,
    map: &SourceMap,
    path: &str,
    owner: &str,
    expr: &ExprContext<'_>,
) -> Result<Params, Diagnostics> {
    let mut diags = Diagnostics::default();
    let mut values = BTreeMap::new();
    let at = |k: &str| if path.is_empty() { k.to_string() } else { format!("{path}.{k}") };
    for (k, v) in mapping {
        let Some(name) = k.as_str() else {
            diags.push(map.error(path, format!("{owner}: parameter names must be strings")));
            continue;
        };
        let p = at(name);
        let spec = specs.iter().find(|s| s.name == name);
        let Some(spec) = spec else {
            if open {
                if let Some(pv) = natural(v) {
                    values.insert(name.to_string(), pv);
                }
                continue;
            }
            let known: Vec<&str> = specs.iter().map(|s| s.name).collect();
            let hint = if known.is_empty() {
                "it takes no parameters".to_string()
            } else {
                format!("expected one of: {}", known.join(", "))
            };
            diags.push(map.error(&p, format!("unknown parameter `{name}` for {owner}; {hint}")));
            continue;
        };
        // `= expr`: a Rhai expression over the task's variables.
        let evaluated;
        let v = match v.as_str().and_then(|s| s.trim_start().strip_prefix('=')) {
            Some(src) if !matches!(spec.kind, ParamKind::Text | ParamKind::Path) => {
                let (line, col) = map.position(&p);
                let origin = ScriptOrigin { file: map.file().to_path_buf(), line, col };
                match expr.vars {
                    None => match expr.engine.engine().compile_expression(src) {
                        Ok(_) => continue,
                        Err(e) => {
                            diags.push(map.error(&p, format!("parameter `{name}`: expression: {}", e.0)));
                            continue;
                        }
                    },
                    Some(vars) => match expr.engine.eval_constant(src, vars, &origin) {
                        Ok(d) => match dynamic_to_value(&d) {
                            Some(val) => {
                                evaluated = val;
                                &evaluated
                            }
                            None => {
                                diags.push(map.error(
                                    &p,
                                    format!("parameter `{name}`: expression gave {}", d.type_name()),
                                ));
                                continue;
                            }
                        },
                        Err(e) => {
                            diags.push(
                                map.error(&p, format!("parameter `{name}`: expression: {}", e.message)),
                            );
                            continue;
                        }
                    },
                }
            }
            _ => v,
        };
        match check(spec, v) {
            Ok(ParamValue::Text(t)) if spec.kind == ParamKind::Path => {
                let resolved = crate::files::relative(map.file(), &t);
                values.insert(name.to_string(), ParamValue::Text(resolved.to_string_lossy().into_owned()));
            }
            Ok(pv) => {
                values.insert(name.to_string(), pv);
            }
            Err(msg) => diags.push(map.error(&p, format!("parameter `{name}` of {owner}: {msg}"))),
        }
    }
    for s in specs {
        if matches!(s.default, super::ParamDefault::Required)
            && !values.contains_key(s.name)
            && !mapping.contains_key(s.name)
        {
            diags.push(
                map.error(path, format!("{owner}: missing required parameter `{}` ({})", s.name, s.doc)),
            );
        }
    }
    diags.into_result()?;
    let mut params = Params::from_map(values);
    params.fill_defaults(specs);
    Ok(params)
}

fn natural(v: &Value) -> Option<ParamValue> {
    match v {
        Value::Bool(b) => Some(ParamValue::Bool(*b)),
        Value::Number(n) if n.is_i64() => n.as_i64().map(ParamValue::Integer),
        Value::Number(n) => n.as_f64().map(ParamValue::Scalar),
        Value::String(s) => Some(ParamValue::Text(s.clone())),
        Value::Sequence(s) => s.iter().map(number).collect::<Option<Vec<_>>>().map(ParamValue::Vector),
        _ => None,
    }
}

fn check_number(spec: &ParamSpec, x: f64) -> Result<f64, String> {
    if !x.is_finite() {
        return Err(format!("must be a finite number, got {x}"));
    }
    if !spec.in_range(x) {
        return Err(format!("{x} is out of range {} [{}]", spec.range_text(), spec.unit));
    }
    Ok(x)
}

fn check(spec: &ParamSpec, v: &Value) -> Result<ParamValue, String> {
    let want = || format!("expected {}, got {}", spec.type_name(), describe(v));
    match spec.kind {
        ParamKind::Scalar => {
            let x = number(v).ok_or_else(want)?;
            Ok(ParamValue::Scalar(check_number(spec, x)?))
        }
        ParamKind::Integer => {
            let Value::Number(n) = v else { return Err(want()) };
            let i = n.as_i64().ok_or_else(want)?;
            check_number(spec, i as f64)?;
            Ok(ParamValue::Integer(i))
        }
        ParamKind::Vector(len) => {
            let Value::Sequence(items) = v else { return Err(want()) };
            if items.len() != len {
                return Err(format!("expected {len} numbers, got {}", items.len()));
            }
            let mut out = Vec::with_capacity(len);
            for (i, item) in items.iter().enumerate() {
                let x = number(item)
                    .ok_or_else(|| format!("element {i}: expected a number, got {}", describe(item)))?;
                out.push(check_number(spec, x).map_err(|e| format!("element {i}: {e}"))?);
            }
            Ok(ParamValue::Vector(out))
        }
        ParamKind::Bool => v.as_bool().map(ParamValue::Bool).ok_or_else(want),
        ParamKind::Text => v.as_str().map(|s| ParamValue::Text(s.to_string())).ok_or_else(want),
        ParamKind::Path => v.as_str().map(|s| ParamValue::Text(s.to_string())).ok_or_else(want),
        ParamKind::Choice(names) => match v.as_str() {
            Some(s) if names.contains(&s) => Ok(ParamValue::Text(s.to_string())),
            _ => Err(format!("expected one of {}, got {}", names.join(", "), describe(v))),
        },
    }
}
