//! The parameters every sampler backend declares, once, and their checked reads.
//!
//! A backend lists [`MODEL`] (or a copy with its own doc), [`SEED`] and its [`threads`] in its
//! spec table and reads them back through [`model_path`], [`seed`] and [`thread_count`].

use super::{BackendError, EngineError};
use std::path::Path;
use tacdiff_core::params::{Choice, Param, ParamValue, Params};

/// The model file.
pub const MODEL: Param<str> = Param::path(
    "model",
    None,
    "Weights: a safetensors file; its config is the JSON file of the same name beside it (df3.safetensors -> df3.json), else the file's metadata.",
);

/// The noise seed (an integer that f64 holds exactly: the YAML reader's numbers are f64).
pub const SEED: Param<i64> = Param::integer(
    "seed",
    0,
    0.0,
    9.007_199_254_740_992e15,
    "Seed of the sampling noise (ChaCha8, Box-Muller; the same stream in every backend).",
);

/// Threads per action, 1 to `max` (default 1); `doc` says whose threads they are.
pub const fn threads(max: f64, doc: &'static str) -> Param<i64> {
    Param::integer("threads", 1, 1.0, max, doc)
}

/// The model path; `what` names the files the backend takes, for the error when it is missing.
pub fn model_path<'a, E: EngineError>(
    params: &'a Params,
    model: Param<str>,
    what: &str,
) -> Result<&'a Path, BackendError<E>> {
    let path = params.get(model);
    if path.is_empty() {
        return Err(BackendError::Option(format!("`{}` ({what}) is required", model.name())));
    }
    Ok(Path::new(path))
}

/// The noise seed.
pub fn seed<E: EngineError>(params: &Params) -> Result<u64, BackendError<E>> {
    let seed = params.get(SEED);
    u64::try_from(seed).map_err(|_| BackendError::Option(format!("seed = {seed} (must be >= 0)")))
}

/// The thread count of `param` (made by [`threads`]); 0 means 1.
pub fn thread_count<E: EngineError>(params: &Params, param: Param<i64>) -> Result<usize, BackendError<E>> {
    let spec = param.spec();
    match params.get(param) {
        0 => Ok(1),
        t if spec.in_range(t as f64) => Ok(t as usize),
        t => Err(BackendError::Option(format!("threads = {t} ({}..={})", spec.min, spec.max))),
    }
}

/// A choice, refusing a name outside `C::NAMES` with the names allowed (task files are checked
/// when loaded; this covers parameters built in code).
pub fn checked_choice<C: Choice, E: EngineError>(
    params: &Params,
    param: Param<C>,
) -> Result<C, BackendError<E>> {
    if let Some(ParamValue::Text(t)) = params.value(param.name())
        && !C::NAMES.contains(&t.as_str())
    {
        return Err(BackendError::Option(format!("{} `{t}` (one of {})", param.name(), C::NAMES.join(", "))));
    }
    Ok(params.get(param))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::{BackendError, NoEngine};
    use tacdiff_core::params::ParamSpec;

    type R<T> = Result<T, BackendError<NoEngine>>;

    #[derive(Clone, Copy, Debug, PartialEq)]
    enum Size {
        Small,
        Large,
    }
    impl Choice for Size {
        const NAMES: &'static [&'static str] = &["small", "large"];
        fn from_index(i: usize) -> Option<Self> {
            [Size::Small, Size::Large].get(i).copied()
        }
    }

    const THREADS: Param<i64> = threads(2.0, "t");
    const SIZE: Param<Size> = Param::choice("size", "large", "s");
    const SPECS: &[ParamSpec] = &[MODEL.spec(), SEED.spec(), THREADS.spec(), SIZE.spec()];

    fn with(name: &str, v: ParamValue) -> Params {
        let mut p = Params::defaults(SPECS);
        p.set(name, v);
        p
    }

    #[test]
    fn reads_the_shared_group_and_refuses_bad_values_with_their_names() {
        let p = with("model", ParamValue::Text("m.safetensors".into()));
        assert_eq!(model_path::<NoEngine>(&p, MODEL, "a file").ok(), Some(Path::new("m.safetensors")));
        let defaults = Params::defaults(SPECS);
        let missing: R<&Path> = model_path(&defaults, MODEL, "a safetensors path");
        assert_eq!(
            missing.err().map(|e| e.to_string()).as_deref(),
            Some("invalid option: `model` (a safetensors path) is required")
        );
        assert_eq!(seed::<NoEngine>(&with("seed", ParamValue::Integer(42))).ok(), Some(42));
        assert!(seed::<NoEngine>(&with("seed", ParamValue::Integer(-1))).is_err());
        assert_eq!(thread_count::<NoEngine>(&with("threads", ParamValue::Integer(0)), THREADS).ok(), Some(1));
        assert_eq!(thread_count::<NoEngine>(&with("threads", ParamValue::Integer(2)), THREADS).ok(), Some(2));
        let three: R<usize> = thread_count(&with("threads", ParamValue::Integer(3)), THREADS);
        assert_eq!(
            three.err().map(|e| e.to_string()).as_deref(),
            Some("invalid option: threads = 3 (1..=2)")
        );
        assert!(Params::defaults(SPECS).take_undeclared_reads().is_empty());
    }

    #[test]
    fn a_choice_outside_its_names_is_refused_listing_them() {
        assert_eq!(checked_choice::<Size, NoEngine>(&Params::defaults(SPECS), SIZE).ok(), Some(Size::Large));
        let small = with("size", ParamValue::Text("small".into()));
        assert_eq!(checked_choice::<Size, NoEngine>(&small, SIZE).ok(), Some(Size::Small));
        let bad: R<Size> = checked_choice(&with("size", ParamValue::Text("huge".into())), SIZE);
        assert_eq!(
            bad.err().map(|e| e.to_string()).as_deref(),
            Some("invalid option: size `huge` (one of small, large)")
        );
    }
}
