//! The plugin registry: built-in plugins registered statically, external ones loaded from
//! `cdylib`s through the C ABI of [`tacdiff_abi`].

mod external;
mod external_driver;
mod external_params;
mod external_pose;
mod external_primitive;
mod registry;

pub use external::{ExternalLibrary, load_library};
pub use external_driver::ExternalDriverFactory;
pub use external_primitive::ExternalPrimitiveFactory;
pub use registry::{PluginEntry, PluginKind, PluginSource, Registry, discoverable};

pub use crate::error::PluginError;

/// Builds a plugin with [`contain`], then refuses it if it read parameters it did not declare
/// (a plugin bug that would otherwise run on NaN, 0 or "").
pub fn create_checked<T>(
    params: &crate::params::Params,
    f: impl FnOnce() -> Result<T, PluginError>,
) -> Result<T, PluginError> {
    let _ = params.take_undeclared_reads();
    let built = contain(f)?;
    let missed = params.take_undeclared_reads();
    if missed.is_empty() {
        Ok(built)
    } else {
        Err(PluginError::failed(format!(
            "read parameters it does not declare (or of another type): {}; this is a bug in the plugin",
            missed.join(", ")
        )))
    }
}

/// Runs `f`, turning a panic into [`PluginError::Panicked`]: how built-in plugins are contained.
pub fn contain<T>(f: impl FnOnce() -> Result<T, PluginError>) -> Result<T, PluginError> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(p) => {
            let msg = if let Some(s) = p.downcast_ref::<&str>() {
                (*s).to_string()
            } else if let Some(s) = p.downcast_ref::<String>() {
                s.clone()
            } else {
                "unknown panic".to_string()
            };
            Err(PluginError::Panicked(msg))
        }
    }
}
