//! Typed parameter constants: one declaration serves the spec table (validation, reference) and
//! the reader, so a misspelt name is a compile error and a read always has the declared type.
//!
//! ```
//! use tacdiff_core::params::{Param, ParamSpec, Params};
//! const PUSH: Param<f64> = Param::scalar("push_n", "N", 10.0, 0.0, 100.0, "push along tool z");
//! const STIFFNESS: Param<[f64; 6]> =
//!     Param::vector("stiffness", "N/m, Nm/rad", &[500.0, 500.0, 800.0, 100.0, 100.0, 100.0], 0.0, 1e4, "K_x");
//! const SPECS: &[ParamSpec] = &[PUSH.spec(), STIFFNESS.spec()];
//! let p = Params::defaults(SPECS);
//! assert_eq!(p.get(PUSH), 10.0);
//! assert_eq!(p.get(STIFFNESS)[2], 800.0);
//! ```

use super::{ParamDefault, ParamKind, ParamSpec, ParamValue, Params};
use std::marker::PhantomData;

/// A declared parameter whose reads have type `T`'s [`ParamType::Value`].
///
/// Reading a constant that the component did not list in its specs yields the type's neutral
/// value and is recorded; the framework refuses the component right after it is built
/// ([`crate::plugin::create_checked`]), so such a mistake is a load error, never a silent NaN.
pub struct Param<T: ?Sized> {
    spec: ParamSpec,
    kind: PhantomData<fn() -> T>,
}

impl<T: ?Sized> Clone for Param<T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T: ?Sized> Copy for Param<T> {}

impl<T: ?Sized> std::fmt::Debug for Param<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("Param").field(&self.spec.name).finish()
    }
}

impl<T: ?Sized> Param<T> {
    const fn wrap(spec: ParamSpec) -> Self {
        Self { spec, kind: PhantomData }
    }

    /// The spec, for the component's table.
    pub const fn spec(&self) -> ParamSpec {
        self.spec
    }

    /// The name as written in YAML.
    pub const fn name(&self) -> &'static str {
        self.spec.name
    }

    /// The same parameter with exclusive bounds.
    pub const fn open_range(self) -> Self {
        Self::wrap(self.spec.open_range())
    }

    /// The same parameter with another default (a shared group's member where one component needs
    /// a different starting value).
    pub const fn with_default(mut self, default: ParamDefault) -> Self {
        self.spec.default = default;
        self
    }

    /// The same parameter with other bounds (a shared group's member that one component allows
    /// further).
    pub const fn with_range(mut self, min: f64, max: f64) -> Self {
        self.spec.min = min;
        self.spec.max = max;
        self
    }

    /// The same parameter with another description.
    pub const fn with_doc(mut self, doc: &'static str) -> Self {
        self.spec.doc = doc;
        self
    }
}

impl Param<f64> {
    /// A real number.
    pub const fn scalar(
        name: &'static str,
        unit: &'static str,
        default: f64,
        min: f64,
        max: f64,
        doc: &'static str,
    ) -> Self {
        Self::wrap(ParamSpec::scalar(name, unit, default, min, max, doc))
    }
}

impl<const N: usize> Param<[f64; N]> {
    /// `N` real numbers.
    pub const fn vector(
        name: &'static str,
        unit: &'static str,
        default: &'static [f64; N],
        min: f64,
        max: f64,
        doc: &'static str,
    ) -> Self {
        Self::wrap(ParamSpec::vector(name, unit, default, min, max, doc))
    }
}

impl Param<i64> {
    /// An integer.
    pub const fn integer(name: &'static str, default: i64, min: f64, max: f64, doc: &'static str) -> Self {
        Self::wrap(ParamSpec::integer(name, default, min, max, doc))
    }
}

impl Param<bool> {
    /// true or false.
    pub const fn flag(name: &'static str, default: bool, doc: &'static str) -> Self {
        Self::wrap(ParamSpec::flag(name, default, doc))
    }
}

impl Param<str> {
    /// A string (a name); `None` makes it required.
    pub const fn text(name: &'static str, default: Option<&'static str>, doc: &'static str) -> Self {
        Self::wrap(ParamSpec::text(name, default, doc))
    }

    /// A file path, resolved against the file that names it; `None` makes it required.
    pub const fn path(name: &'static str, default: Option<&'static str>, doc: &'static str) -> Self {
        Self::wrap(ParamSpec::path(name, default, doc))
    }
}

/// A closed set of named values (`precision: f16`, `mode: detect`): an enum whose variants map to
/// the names in [`Choice::NAMES`], in order.
pub trait Choice: Sized + Copy {
    /// The names as written in YAML, one per variant.
    const NAMES: &'static [&'static str];
    /// The variant of `NAMES[index]`.
    fn from_index(index: usize) -> Option<Self>;
}

impl<C: Choice> Param<C> {
    /// One of `C::NAMES`; `default` must be one of them.
    pub const fn choice(name: &'static str, default: &'static str, doc: &'static str) -> Self {
        Self::wrap(ParamSpec {
            name,
            kind: ParamKind::Choice(C::NAMES),
            unit: "",
            default: ParamDefault::Text(default),
            min: 0.0,
            max: 0.0,
            open: false,
            doc,
        })
    }
}

/// How a value of a parameter kind is read from [`Params`].
pub trait ParamType {
    /// What a read returns.
    type Value<'a>;
    /// The value named by `spec`, or `None` when absent or of another type.
    fn read<'a>(params: &'a Params, spec: &ParamSpec) -> Option<Self::Value<'a>>;
    /// What a read of an undeclared parameter returns (the read is recorded and refused).
    fn neutral<'a>(params: &'a Params) -> Self::Value<'a>;
}

impl ParamType for f64 {
    type Value<'a> = f64;
    fn read(params: &Params, spec: &ParamSpec) -> Option<f64> {
        match params.value(spec.name)? {
            ParamValue::Scalar(x) => Some(*x),
            ParamValue::Integer(i) => Some(*i as f64),
            _ => None,
        }
    }
    fn neutral(_: &Params) -> f64 {
        f64::NAN
    }
}

impl<const N: usize> ParamType for [f64; N] {
    type Value<'a> = [f64; N];
    fn read(params: &Params, spec: &ParamSpec) -> Option<[f64; N]> {
        match params.value(spec.name)? {
            ParamValue::Vector(v) => v.as_slice().try_into().ok(),
            _ => None,
        }
    }
    fn neutral(_: &Params) -> [f64; N] {
        [f64::NAN; N]
    }
}

impl ParamType for i64 {
    type Value<'a> = i64;
    fn read(params: &Params, spec: &ParamSpec) -> Option<i64> {
        match params.value(spec.name)? {
            ParamValue::Integer(i) => Some(*i),
            _ => None,
        }
    }
    fn neutral(_: &Params) -> i64 {
        0
    }
}

impl ParamType for bool {
    type Value<'a> = bool;
    fn read(params: &Params, spec: &ParamSpec) -> Option<bool> {
        match params.value(spec.name)? {
            ParamValue::Bool(b) => Some(*b),
            _ => None,
        }
    }
    fn neutral(_: &Params) -> bool {
        false
    }
}

impl ParamType for str {
    type Value<'a> = &'a str;
    fn read<'a>(params: &'a Params, spec: &ParamSpec) -> Option<&'a str> {
        match params.value(spec.name)? {
            ParamValue::Text(t) => Some(t),
            _ => None,
        }
    }
    fn neutral(_: &Params) -> &str {
        ""
    }
}

impl<C: Choice> ParamType for C {
    type Value<'a> = C;
    fn read(params: &Params, spec: &ParamSpec) -> Option<C> {
        match params.value(spec.name)? {
            ParamValue::Text(t) => C::from_index(C::NAMES.iter().position(|n| n == t)?),
            _ => None,
        }
    }
    fn neutral(_: &Params) -> C {
        // The load check refuses the component before this value can act; the first variant is
        // as good as any.
        #[allow(clippy::expect_used)]
        C::from_index(0).expect("a choice has at least one variant")
    }
}

impl Params {
    /// The value of a declared parameter.
    pub fn get<T: ParamType + ?Sized>(&self, param: Param<T>) -> T::Value<'_> {
        match T::read(self, &param.spec) {
            Some(v) => v,
            None => {
                self.record_miss(param.spec.name);
                T::neutral(self)
            }
        }
    }
}

/// The specs of several tables as one array (a component's own parameters plus shared groups),
/// in const context: `const ALL: [ParamSpec; OWN.len() + GROUP.len()] = concat(&[OWN, GROUP]);`.
///
/// # Panics
/// At compile time, when `N` is not the total length.
pub const fn concat<const N: usize>(parts: &[&[ParamSpec]]) -> [ParamSpec; N] {
    const FILLER: ParamSpec = ParamSpec::flag("", false, "");
    let mut out = [FILLER; N];
    let mut k = 0;
    let mut i = 0;
    while i < parts.len() {
        let mut j = 0;
        while j < parts[i].len() {
            out[k] = parts[i][j];
            k += 1;
            j += 1;
        }
        i += 1;
    }
    assert!(k == N, "concat: N is not the total number of specs");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Clone, Copy, Debug, PartialEq)]
    enum Mode {
        Blind,
        Detect,
    }

    impl Choice for Mode {
        const NAMES: &'static [&'static str] = &["blind", "detect"];
        fn from_index(index: usize) -> Option<Self> {
            [Mode::Blind, Mode::Detect].get(index).copied()
        }
    }

    const FORCE: Param<f64> = Param::scalar("force_n", "N", 8.0, 0.0, 100.0, "push");
    const GAINS: Param<[f64; 3]> = Param::vector("gains", "1", &[1.0, 2.0, 3.0], 0.0, 10.0, "g");
    const COUNT: Param<i64> = Param::integer("count", 4, 0.0, 10.0, "n");
    const ON: Param<bool> = Param::flag("on", true, "switch");
    const NAME: Param<str> = Param::text("name", Some("peg"), "name");
    const MODE: Param<Mode> = Param::choice("mode", "detect", "search mode");
    const OWN: &[ParamSpec] = &[FORCE.spec(), GAINS.spec(), COUNT.spec()];
    const GROUP: &[ParamSpec] = &[ON.spec(), NAME.spec(), MODE.spec()];
    const ALL: [ParamSpec; OWN.len() + GROUP.len()] = concat(&[OWN, GROUP]);

    #[test]
    fn every_kind_reads_its_default_with_its_type() {
        let p = Params::defaults(&ALL);
        assert_eq!(p.get(FORCE), 8.0);
        assert_eq!(p.get(GAINS), [1.0, 2.0, 3.0]);
        assert_eq!(p.get(COUNT), 4);
        assert!(p.get(ON));
        assert_eq!(p.get(NAME), "peg");
        assert_eq!(p.get(MODE), Mode::Detect);
        assert!(p.take_undeclared_reads().is_empty());
    }

    #[test]
    fn a_constant_missing_from_the_table_is_recorded_with_its_name() {
        let p = Params::defaults(OWN);
        assert!(p.get(FORCE).is_finite());
        assert_eq!(p.get(MODE), Mode::Blind);
        assert!(p.get(FORCE.with_doc("other")).is_finite());
        assert_eq!(p.take_undeclared_reads(), vec!["mode".to_string()]);
    }

    #[test]
    fn concat_keeps_the_order_of_the_parts() {
        let names: Vec<_> = ALL.iter().map(|s| s.name).collect();
        assert_eq!(names, ["force_n", "gains", "count", "on", "name", "mode"]);
    }
}
