//! TacDiffusion through libtorch (`tch` 0.27, libtorch 2.15 from the pinned PyPI wheel):
//!
//! - [`train`]: DDPM training of the noise estimator from expert demonstrations (Adam, cosine
//!   decay, 80/20 split, validation every 5 epochs), on the CPU. CUDA is not used: the build
//!   links only `libtorch_cpu` (the wheel's CUDA libraries beyond the runtime are not installed).
//! - [`TorchPolicy`] / [`TorchFactory`]: the `torch` policy backend, running the same sampler
//!   on the same noise as the `native` and `onnx` backends.
//!
//! Weights travel as [`tacdiff_diffusion_model::Model`] (safetensors, PyTorch `state_dict`
//! names), so a model trained here runs in every backend.
//!
//! libtorch is found at build time through `LIBTORCH` (`.cargo/config.toml` points it at
//! `.runtime/libtorch`, made by `scripts/setup-libtorch.sh`); the build script adds an rpath.
#![warn(missing_docs)]

mod convert;
mod net;
mod policy;
mod train;

pub use convert::{load_into, model_from};
pub use net::TorchNet;
pub use policy::{TorchFactory, TorchPolicy};
pub use train::{EpochRecord, StepProgress, TrainConfig, TrainOutcome, TrainingSet, denoising_loss, train};

use tacdiff_core::plugin::PluginError;
use tacdiff_diffusion_model::ModelError;
use thiserror::Error;

/// Errors of the libtorch backend and the trainer.
#[derive(Debug, Error)]
pub enum TorchError {
    /// The model file or config.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The torch module and the model file disagree on a tensor.
    #[error("weight layout: {0}")]
    Layout(String),
    /// libtorch reported an error.
    #[error("libtorch: {0}")]
    Torch(String),
    /// A model the backend cannot run.
    #[error("model unsupported by the policy: {0}")]
    Unsupported(String),
    /// A bad option.
    #[error("invalid option: {0}")]
    Option(String),
    /// Bad input data.
    #[error("invalid input: {0}")]
    Input(String),
    /// The sampler or the training loss became non-finite.
    #[error("non-finite result {0:?}")]
    NonFinite(Vec<f32>),
}

impl From<TorchError> for PluginError {
    fn from(e: TorchError) -> Self {
        match e {
            TorchError::Option(_) | TorchError::Model(_) | TorchError::Unsupported(_) => {
                PluginError::Params(e.to_string())
            }
            _ => PluginError::from_cause(e),
        }
    }
}
