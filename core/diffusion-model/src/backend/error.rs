//! The error of a sampler backend: the failures all backends share, plus the engine's own.

use crate::ModelError;
use tacdiff_core::plugin::PluginError;
use thiserror::Error;

/// An engine's own failure (a worker thread, ONNX Runtime, libtorch), carried by
/// [`BackendError::Engine`].
pub trait EngineError: std::error::Error + Send + Sync + 'static {
    /// How the plugin layer reports it: a run-time failure unless the engine knows better (a
    /// library that cannot be loaded is a load error).
    fn into_plugin_error(self) -> PluginError
    where
        Self: Sized,
    {
        PluginError::from_cause(self)
    }
}

/// Anything that can go wrong building or running a sampler backend whose engine fails with `E`.
#[derive(Debug, Error)]
pub enum BackendError<E: EngineError> {
    /// The model could not be loaded, exported or validated.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The model is valid but not a policy this backend can run (widths, graph inputs).
    #[error("model unsupported by the policy: {0}")]
    Unsupported(String),
    /// A bad option (parameter).
    #[error("invalid option: {0}")]
    Option(String),
    /// Bad runtime input (observation or noise).
    #[error("invalid input: {0}")]
    Input(String),
    /// The sampler produced a non-finite action (weights or inputs far out of range).
    #[error("the sampler produced a non-finite action {0:?}")]
    NonFinite(Vec<f32>),
    /// The engine failed.
    #[error(transparent)]
    Engine(E),
}

impl<E: EngineError> From<BackendError<E>> for PluginError {
    fn from(e: BackendError<E>) -> Self {
        match e {
            BackendError::Option(_) | BackendError::Model(_) | BackendError::Unsupported(_) => {
                PluginError::Params(e.to_string())
            }
            BackendError::Engine(inner) => inner.into_plugin_error(),
            _ => PluginError::from_cause(e),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::error::Error as _;

    #[derive(Debug, Error)]
    enum Engine {
        #[error("worker: {0}")]
        Worker(#[source] std::io::Error),
        #[error("library gone")]
        Library,
    }
    impl EngineError for Engine {
        fn into_plugin_error(self) -> PluginError {
            match self {
                Self::Library => PluginError::Load { path: "lib".into(), reason: self.to_string() },
                Self::Worker(_) => PluginError::from_cause(self),
            }
        }
    }

    #[test]
    fn the_engine_error_keeps_its_cause_and_its_plugin_kind() {
        let e: BackendError<Engine> =
            BackendError::Engine(Engine::Worker(std::io::Error::other("no threads left")));
        assert_eq!(e.to_string(), "worker: no threads left");
        assert_eq!(e.source().map(|s| s.to_string()).as_deref(), Some("no threads left"));
        let plugin = PluginError::from(e);
        assert!(matches!(plugin, PluginError::Library(_)), "{plugin:?}");
        assert_eq!(plugin.to_string(), "worker: no threads left");
        assert_eq!(
            plugin.cause().and_then(|c| c.source()).map(|s| s.to_string()).as_deref(),
            Some("no threads left")
        );
        let lib = PluginError::from(BackendError::Engine(Engine::Library));
        assert_eq!(lib, PluginError::Load { path: "lib".into(), reason: "library gone".into() });
    }

    #[test]
    fn options_and_models_are_parameter_errors_the_rest_run_time_failures() {
        let opt = PluginError::from(BackendError::<Engine>::Option("threads = 3".into()));
        assert_eq!(opt, PluginError::Params("invalid option: threads = 3".into()));
        let model = PluginError::from(BackendError::<Engine>::Model(ModelError::MissingWeight("fc1".into())));
        assert!(matches!(model, PluginError::Params(_)), "{model:?}");
        let nan = PluginError::from(BackendError::<Engine>::NonFinite(vec![f32::NAN]));
        assert!(matches!(nan, PluginError::Library(_)), "{nan:?}");
        assert_eq!(nan.to_string(), "the sampler produced a non-finite action [NaN]");
    }
}
