//! Parameters a driver or primitive plugin declares, so that the host validates task and tree
//! files against them (type, range, unknown names, with file:line:col) before the plugin sees a
//! value, and lists them in `tacdiff plugins`.

use std::ffi::{CStr, c_char};

/// One declared real-number parameter. The host passes the resolved values to `create` as an
/// array of `f64` in declaration order, each within `[min, max]`, the default where the file
/// gives none.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct ParamDecl {
    /// Name as written in YAML (NUL-terminated, static), units in the name where ambiguous:
    /// `force_threshold_n`, `speed_m_s`.
    pub name: *const c_char,
    /// SI unit (NUL-terminated, static): "N", "m/s", "1" for dimensionless.
    pub unit: *const c_char,
    /// What it does (NUL-terminated, static).
    pub doc: *const c_char,
    /// Value when the file gives none; must lie within the bounds.
    pub default: f64,
    /// Lower bound, inclusive.
    pub min: f64,
    /// Upper bound, inclusive.
    pub max: f64,
}

// SAFETY: the pointers point at immutable static strings of the plugin library.
unsafe impl Sync for ParamDecl {}

impl ParamDecl {
    /// A real-number parameter with its unit, default and inclusive bounds.
    pub const fn scalar(
        name: &'static CStr,
        unit: &'static CStr,
        default: f64,
        min: f64,
        max: f64,
        doc: &'static CStr,
    ) -> Self {
        Self { name: name.as_ptr(), unit: unit.as_ptr(), doc: doc.as_ptr(), default, min, max }
    }
}
