//! The parameter declarations of external drivers and primitives, turned into the host's
//! [`ParamSpec`]s so that task and tree files are checked against them like built-ins.

use crate::params::{ParamSpec, ParamValue, Params};
use crate::plugin::PluginError;
use std::ffi::{CStr, c_char};
use tacdiff_abi::ParamDecl;

/// More than any plugin needs; a larger count is a corrupt vtable.
const MAX_PARAMS: usize = 256;

/// Reads and checks a library's declarations. The specs are leaked on purpose: [`ParamSpec`]
/// holds `&'static str`, the library is loaded once per registry, and a few hundred bytes per
/// library outlive nothing that matters.
pub(super) fn declared(decls: *const ParamDecl, count: usize) -> Result<&'static [ParamSpec], String> {
    if count > MAX_PARAMS {
        return Err(format!("it declares {count} parameters (at most {MAX_PARAMS})"));
    }
    if count > 0 && decls.is_null() {
        return Err(format!("it declares {count} parameters but gives no table"));
    }
    let decls = if count == 0 {
        &[][..]
    } else {
        // SAFETY: the library's static table of `count` declarations, alive while it is loaded.
        unsafe { std::slice::from_raw_parts(decls, count) }
    };
    let mut specs = Vec::with_capacity(count);
    for (i, d) in decls.iter().enumerate() {
        let name = text(d.name);
        let valid_name = !name.is_empty()
            && name.bytes().all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_');
        if !valid_name {
            return Err(format!("parameter {i} has the name {name:?}; names are lower-case snake_case"));
        }
        if specs.iter().any(|s: &ParamSpec| s.name == name) {
            return Err(format!("parameter `{name}` is declared twice"));
        }
        if d.min.is_nan() || d.max.is_nan() || d.min > d.max {
            return Err(format!("parameter `{name}` has the bounds [{}, {}]", d.min, d.max));
        }
        if !(d.default.is_finite() && d.default >= d.min && d.default <= d.max) {
            return Err(format!(
                "parameter `{name}` has the default {} outside its bounds [{}, {}]",
                d.default, d.min, d.max
            ));
        }
        specs.push(ParamSpec::scalar(
            leak(name),
            leak(text(d.unit)),
            d.default,
            d.min,
            d.max,
            leak(text(d.doc)),
        ));
    }
    Ok(Box::leak(specs.into_boxed_slice()))
}

fn text(p: *const c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        // SAFETY: NUL-terminated static string by the ABI.
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }
}

fn leak(s: String) -> &'static str {
    Box::leak(s.into_boxed_str())
}

/// The values to pass to `create`, in declaration order, defaults filled in. Checked again here
/// because a caller may build [`Params`] without a file.
pub(super) fn values(specs: &[ParamSpec], params: &Params) -> Result<Vec<f64>, PluginError> {
    let mut full = params.clone();
    full.fill_defaults(specs);
    let mut out = Vec::with_capacity(specs.len());
    for s in specs {
        // Specs that come at run time have no typed constant; a missing or non-number value is
        // NaN, which the range check refuses.
        let x = match full.value(s.name) {
            Some(ParamValue::Scalar(x)) => *x,
            Some(ParamValue::Integer(i)) => *i as f64,
            _ => f64::NAN,
        };
        if !s.in_range(x) {
            return Err(PluginError::Params(format!(
                "`{}` must be a number in {} {}, got {x}",
                s.name,
                s.range_text(),
                s.unit
            )));
        }
        out.push(x);
    }
    if let Some((name, _)) = params.iter().find(|(n, _)| !specs.iter().any(|s| s.name == n.as_str())) {
        return Err(PluginError::Params(format!("unknown parameter `{name}`")));
    }
    Ok(out)
}
