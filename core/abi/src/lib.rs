//! The C ABI that external tacdiff plugins export.
//!
//! A plugin is a `cdylib` exporting one symbol, [`ENTRY_SYMBOL`], of type [`EntryFn`]. The host
//! calls it, reads [`PluginDescriptor::api_version`] first (its offset never changes between
//! versions) and refuses the library unless it equals [`API_VERSION`]. Only then does it read the
//! rest of the descriptor and the vtable for the plugin's kind.
//!
//! Every function in a vtable returns a status code instead of unwinding: a Rust panic must never
//! cross an `extern "C"` boundary (it aborts the process). The [`export_filter!`] and
//! [`export_policy!`] macros wrap a plugin's Rust code in `catch_unwind` and turn a panic into
//! [`STATUS_PANIC`] plus a message the host can read back.
#![warn(missing_docs)]

use std::ffi::c_char;
use std::ffi::c_void;

pub mod decl;
pub mod driver;
#[doc(hidden)]
pub mod export;
pub mod params;
pub mod primitive;

pub use decl::ParamDecl;
pub use driver::{DriverContext, DriverInfo, DriverState, DriverVTable, ExportDriver, TrialSetup};
pub use primitive::{ExportPrimitive, PrimitiveCommand, PrimitiveInput, PrimitiveStatus, PrimitiveVTable};

/// Version of this ABI. Bumped on any change to the descriptor or a vtable layout.
pub const API_VERSION: u32 = 1;

/// Name of the one symbol an external plugin exports (NUL-terminated for `dlsym`).
pub const ENTRY_SYMBOL: &[u8] = b"tacdiff_plugin_entry\0";

/// Signature of [`ENTRY_SYMBOL`].
pub type EntryFn = unsafe extern "C" fn() -> *const PluginDescriptor;

/// Status: the call succeeded.
pub const STATUS_OK: i32 = 0;
/// Status: the plugin reported an error; read it with `last_error`.
pub const STATUS_ERROR: i32 = 1;
/// Status: the plugin panicked; the panic was caught inside the plugin.
pub const STATUS_PANIC: i32 = 2;

/// Plugin kinds, as stored in [`PluginDescriptor::kind`].
pub mod kind {
    /// A feed-forward filter ([`crate::FilterVTable`]).
    pub const FILTER: u32 = 1;
    /// A policy backend ([`crate::PolicyVTable`]).
    pub const POLICY: u32 = 2;
    /// A robot driver ([`crate::DriverVTable`]).
    pub const DRIVER: u32 = 3;
    /// A tree primitive ([`crate::PrimitiveVTable`]).
    pub const PRIMITIVE: u32 = 4;
}

/// What [`ENTRY_SYMBOL`] returns. `api_version` must stay the first field forever.
#[repr(C)]
pub struct PluginDescriptor {
    /// Must equal [`API_VERSION`] or the host refuses the plugin without reading further.
    pub api_version: u32,
    /// One of the [`kind`] constants.
    pub kind: u32,
    /// Plugin name (NUL-terminated, static).
    pub name: *const c_char,
    /// One-line description (NUL-terminated, static).
    pub description: *const c_char,
    /// Points at the vtable for `kind`: [`FilterVTable`], [`PolicyVTable`], [`DriverVTable`] or
    /// [`PrimitiveVTable`].
    pub vtable: *const c_void,
}

// SAFETY: the descriptor only holds pointers to static, immutable data.
unsafe impl Sync for PluginDescriptor {}

/// Functions of a filter plugin. Vectors are 6 `f64` values: force x y z [N], torque x y z [Nm].
#[repr(C)]
pub struct FilterVTable {
    /// Creates an instance from a JSON object of parameters (`params`, `len` bytes, UTF-8).
    /// Writes the instance into `out`. On failure returns a non-OK status; the message is then
    /// available from `last_error(null)`.
    pub create: unsafe extern "C" fn(params: *const u8, len: usize, out: *mut *mut c_void) -> i32,
    /// Resets the filter so that its output starts at `initial` with zero rate.
    pub reset: unsafe extern "C" fn(instance: *mut c_void, initial: *const f64) -> i32,
    /// Advances one 1 ms control tick towards `target`, writing the filtered value to `out`.
    pub step: unsafe extern "C" fn(instance: *mut c_void, target: *const f64, out: *mut f64) -> i32,
    /// Frees an instance.
    pub destroy: unsafe extern "C" fn(instance: *mut c_void),
    /// Copies the last error message of `instance` (or of the library, when null) into `buf`
    /// (at most `cap` bytes, not NUL-terminated) and returns its full length.
    pub last_error: unsafe extern "C" fn(instance: *mut c_void, buf: *mut u8, cap: usize) -> usize,
}

/// Functions of a policy plugin. Input: 36 `f32` (current and previous observation); output: 6
/// `f32` feed-forward wrench [N, Nm].
#[repr(C)]
pub struct PolicyVTable {
    /// Creates an instance from JSON parameters, as [`FilterVTable::create`].
    pub create: unsafe extern "C" fn(params: *const u8, len: usize, out: *mut *mut c_void) -> i32,
    /// Reseeds the policy's random source.
    pub reset: unsafe extern "C" fn(instance: *mut c_void, seed: u64) -> i32,
    /// Computes one action.
    pub act: unsafe extern "C" fn(instance: *mut c_void, input: *const f32, out: *mut f32) -> i32,
    /// Frees an instance.
    pub destroy: unsafe extern "C" fn(instance: *mut c_void),
    /// As [`FilterVTable::last_error`].
    pub last_error: unsafe extern "C" fn(instance: *mut c_void, buf: *mut u8, cap: usize) -> usize,
}

/// The Rust side of a filter plugin, for use with [`export_filter!`].
pub trait ExportFilter: Sized + 'static {
    /// Builds the filter from its JSON parameters.
    fn create(params_json: &str) -> Result<Self, String>;
    /// Output starts at `initial`, with zero rate.
    fn reset(&mut self, initial: &[f64; 6]);
    /// One 1 ms tick towards `target`.
    fn step(&mut self, target: &[f64; 6]) -> [f64; 6];
}

/// The Rust side of a policy plugin, for use with [`export_policy!`].
pub trait ExportPolicy: Sized + 'static {
    /// Builds the policy from its JSON parameters.
    fn create(params_json: &str) -> Result<Self, String>;
    /// Reseeds.
    fn reset(&mut self, seed: u64);
    /// One action from 36 observation values.
    fn act(&mut self, input: &[f32; 36]) -> Result<[f32; 6], String>;
}
