//! Typed, documented parameters of plugins and primitives.
//!
//! Every plugin declares its parameters as [`ParamSpec`]s. The same table validates task and tree
//! files (type, range, unknown names) and generates the reference (`tacdiff primitives`), so the
//! docs cannot drift from the code.

use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::Mutex;

/// The type of a parameter.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ParamKind {
    /// A real number.
    Scalar,
    /// A list of exactly N real numbers.
    Vector(usize),
    /// An integer.
    Integer,
    /// true or false.
    Bool,
    /// A string (a name).
    Text,
    /// A file path, resolved relative to the file that names it.
    Path,
    /// One of a closed set of names (see [`Choice`]).
    Choice(&'static [&'static str]),
}

/// A parameter's default.
#[derive(Clone, Copy, Debug, Serialize)]
#[serde(untagged)]
pub enum ParamDefault {
    /// No default: the parameter must be given.
    Required,
    /// A scalar default.
    Scalar(f64),
    /// A vector default.
    Vector(&'static [f64]),
    /// An integer default.
    Integer(i64),
    /// A boolean default.
    Bool(bool),
    /// A text default.
    Text(&'static str),
}

/// One declared parameter.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct ParamSpec {
    /// Name as written in YAML (units in the name where ambiguous: `force_n`, `speed_m_s`).
    pub name: &'static str,
    /// Type.
    pub kind: ParamKind,
    /// SI unit of each value ("N", "m/s", "1" for dimensionless).
    pub unit: &'static str,
    /// Default value.
    pub default: ParamDefault,
    /// Lower bound of each numeric value.
    pub min: f64,
    /// Upper bound of each numeric value.
    pub max: f64,
    /// Whether the bounds are exclusive: (min, max) instead of [min, max].
    pub open: bool,
    /// What it does.
    pub doc: &'static str,
}

impl ParamSpec {
    /// A real-number parameter.
    pub const fn scalar(
        name: &'static str,
        unit: &'static str,
        default: f64,
        min: f64,
        max: f64,
        doc: &'static str,
    ) -> Self {
        Self {
            name,
            kind: ParamKind::Scalar,
            unit,
            default: ParamDefault::Scalar(default),
            min,
            max,
            open: false,
            doc,
        }
    }

    /// A parameter of `N` real numbers.
    pub const fn vector(
        name: &'static str,
        unit: &'static str,
        default: &'static [f64],
        min: f64,
        max: f64,
        doc: &'static str,
    ) -> Self {
        Self {
            name,
            kind: ParamKind::Vector(default.len()),
            unit,
            default: ParamDefault::Vector(default),
            min,
            max,
            open: false,
            doc,
        }
    }

    /// An integer parameter.
    pub const fn integer(name: &'static str, default: i64, min: f64, max: f64, doc: &'static str) -> Self {
        Self {
            name,
            kind: ParamKind::Integer,
            unit: "1",
            default: ParamDefault::Integer(default),
            min,
            max,
            open: false,
            doc,
        }
    }

    /// A boolean parameter.
    pub const fn flag(name: &'static str, default: bool, doc: &'static str) -> Self {
        Self {
            name,
            kind: ParamKind::Bool,
            unit: "",
            default: ParamDefault::Bool(default),
            min: 0.0,
            max: 1.0,
            open: false,
            doc,
        }
    }

    /// A text parameter; `default` of `None` makes it required.
    pub const fn text(name: &'static str, default: Option<&'static str>, doc: &'static str) -> Self {
        let default = match default {
            Some(t) => ParamDefault::Text(t),
            None => ParamDefault::Required,
        };
        Self { name, kind: ParamKind::Text, unit: "", default, min: 0.0, max: 0.0, open: false, doc }
    }

    /// The same parameter with exclusive bounds.
    pub const fn open_range(mut self) -> Self {
        self.open = true;
        self
    }

    /// Whether `x` lies within the bounds.
    pub fn in_range(&self, x: f64) -> bool {
        if self.open { x > self.min && x < self.max } else { x >= self.min && x <= self.max }
    }

    /// The bounds as text: `[0, 1]` or `(0, 2)`.
    pub fn range_text(&self) -> String {
        let (l, r) = if self.open { ('(', ')') } else { ('[', ']') };
        let fmt = |x: f64| {
            if x == f64::INFINITY {
                "inf".to_string()
            } else if x == f64::NEG_INFINITY {
                "-inf".to_string()
            } else {
                format!("{x}")
            }
        };
        format!("{l}{}, {}{r}", fmt(self.min), fmt(self.max))
    }

    /// A path parameter; `default` of `None` makes it required.
    pub const fn path(name: &'static str, default: Option<&'static str>, doc: &'static str) -> Self {
        let mut s = Self::text(name, default, doc);
        s.kind = ParamKind::Path;
        s
    }

    /// A short rendering of the type, for docs and errors.
    pub fn type_name(&self) -> String {
        match self.kind {
            ParamKind::Scalar => "number".into(),
            ParamKind::Vector(n) => format!("list of {n} numbers"),
            ParamKind::Integer => "integer".into(),
            ParamKind::Bool => "bool".into(),
            ParamKind::Text => "string".into(),
            ParamKind::Path => "path".into(),
            ParamKind::Choice(names) => format!("one of {}", names.join(", ")),
        }
    }
}

/// A resolved parameter value.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum ParamValue {
    /// A real number.
    Scalar(f64),
    /// A list of real numbers.
    Vector(Vec<f64>),
    /// An integer.
    Integer(i64),
    /// A boolean.
    Bool(bool),
    /// A string.
    Text(String),
}

/// A full set of parameters, defaults filled in, already checked against the specs.
///
/// A read ([`Params::get`]) of a constant that is not there (a plugin reading a parameter it did
/// not declare, or one of another type) returns a neutral value and records the name; the framework checks the record right after the
/// plugin is built ([`crate::plugin::create_checked`]) and refuses the plugin with the names.
#[derive(Debug, Default, Serialize)]
pub struct Params {
    values: BTreeMap<String, ParamValue>,
    #[serde(skip)]
    misses: Mutex<Vec<String>>,
}

impl Clone for Params {
    fn clone(&self) -> Self {
        Self { values: self.values.clone(), misses: Mutex::default() }
    }
}

impl Params {
    /// Parameters from already-validated values.
    pub fn from_map(values: BTreeMap<String, ParamValue>) -> Self {
        Self { values, misses: Mutex::default() }
    }

    /// The stored value of `name`, whatever its type.
    pub fn value(&self, name: &str) -> Option<&ParamValue> {
        self.values.get(name)
    }

    pub(crate) fn record_miss(&self, name: &str) {
        if let Ok(mut m) = self.misses.lock()
            && !m.iter().any(|x| x == name)
        {
            m.push(name.to_string());
        }
    }

    /// Names read since the last call that were missing or of another type (and clears them).
    pub fn take_undeclared_reads(&self) -> Vec<String> {
        self.misses.lock().map(|mut m| std::mem::take(&mut *m)).unwrap_or_default()
    }

    /// Fills in every default of `specs` (the parameters a user left out).
    pub fn defaults(specs: &[ParamSpec]) -> Self {
        let mut p = Self::default();
        p.fill_defaults(specs);
        p
    }

    /// Adds defaults for the specs not yet present.
    pub fn fill_defaults(&mut self, specs: &[ParamSpec]) {
        for s in specs {
            if self.values.contains_key(s.name) {
                continue;
            }
            let v = match s.default {
                ParamDefault::Required => continue,
                ParamDefault::Scalar(x) => ParamValue::Scalar(x),
                ParamDefault::Vector(v) => ParamValue::Vector(v.to_vec()),
                ParamDefault::Integer(i) => ParamValue::Integer(i),
                ParamDefault::Bool(b) => ParamValue::Bool(b),
                ParamDefault::Text(t) => ParamValue::Text(t.to_string()),
            };
            self.values.insert(s.name.to_string(), v);
        }
    }

    /// Sets a value.
    pub fn set(&mut self, name: &str, value: ParamValue) {
        self.values.insert(name.to_string(), value);
    }

    /// All values.
    pub fn iter(&self) -> impl Iterator<Item = (&String, &ParamValue)> {
        self.values.iter()
    }

    /// The parameters as a JSON object (what external plugins receive).
    pub fn to_json(&self) -> String {
        serde_json::to_string(&self.values).unwrap_or_else(|_| "{}".to_string())
    }
}

mod typed;
mod yaml;
pub use typed::{Choice, Param, ParamType, concat};
pub use yaml::{ExprContext, params_from_yaml};

#[cfg(test)]
mod undeclared_tests {
    use super::*;
    use crate::plugin::{PluginError, create_checked};

    #[test]
    fn a_plugin_reading_an_undeclared_parameter_is_refused_with_its_name() {
        const FORCE: Param<f64> = Param::scalar("force_n", "N", 8.0, 0.0, 100.0, "push");
        // Declared elsewhere, not in this plugin's table.
        const FORSE: Param<f64> = Param::scalar("forse_n", "N", 8.0, 0.0, 100.0, "push");
        // The same name with another type.
        const FORCE_3: Param<[f64; 3]> = Param::vector("force_n", "N", &[0.0; 3], 0.0, 100.0, "push");
        let p = Params::defaults(&[FORCE.spec()]);
        let ok = create_checked(&p, || Ok(p.get(FORCE)));
        assert_eq!(ok.ok(), Some(8.0));
        let bad = create_checked(&p, || Ok(p.get(FORSE) + p.get(FORCE_3)[0]));
        match bad {
            Err(PluginError::Failed { context: m, .. }) => {
                assert!(m.contains("forse_n") && m.contains("force_n"), "{m}");
            }
            other => panic!("{other:?}"),
        }
    }
}
