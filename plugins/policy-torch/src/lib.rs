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

use tacdiff_diffusion_model::backend::{BackendError, EngineError};
use thiserror::Error;

/// Errors of the libtorch backend and the trainer: the shared backend ones, and libtorch's.
pub type TorchError = BackendError<TorchEngineError>;

/// What fails in libtorch or between it and the model file.
#[derive(Debug, Error)]
pub enum TorchEngineError {
    /// The torch module and the model file disagree on a tensor.
    #[error("weight layout: {0}")]
    Layout(String),
    /// libtorch reported an error.
    #[error("libtorch: {0}")]
    Torch(#[source] tch::TchError),
    /// libtorch failed reading a named tensor.
    #[error("libtorch: reading `{name}`: {source}")]
    Read {
        /// The tensor.
        name: String,
        /// libtorch's reason.
        source: tch::TchError,
    },
    /// The training loss became non-finite.
    #[error("the training loss became non-finite ({0})")]
    NonFiniteLoss(f64),
}

impl EngineError for TorchEngineError {}

impl From<TorchEngineError> for TorchError {
    fn from(e: TorchEngineError) -> Self {
        BackendError::Engine(e)
    }
}

impl From<tch::TchError> for TorchEngineError {
    fn from(e: tch::TchError) -> Self {
        TorchEngineError::Torch(e)
    }
}

/// A libtorch error as the backend's.
pub(crate) fn torch(e: tch::TchError) -> TorchError {
    TorchEngineError::Torch(e).into()
}
