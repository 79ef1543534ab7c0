//! TacDiffusion's noise estimator, shared by every backend, the trainer and the exporter.
//!
//! - [`ModelConfig`]: architecture and sampler settings (JSON beside the weights). Defaults
//!   follow the authors' released code, not the paper, where the two differ: beta2 = 0.02
//!   (paper: 0.01), 8 extra denoising calls at t = 1 (paper: none), no normalisation.
//! - [`layout`]: tensor names (PyTorch's) and shapes; [`ModelConfig::parameter_count`] equals
//!   2N^2 + 541N + 53040.
//! - [`Model`]: typed weights, random init, safetensors I/O ([`Model::load`], [`Model::save`]).
//! - [`Schedule`]: the DDPM schedule (beta[0] = b1, alpha_bar includes index 0).
//! - [`Model::forward`] and [`Model::sample`]: the reference f32 forward pass and sampler.
//! - [`noise`]: the seeded noise every backend draws the same way.
//! - [`backend`]: what the `native`, `onnx` and `torch` policy backends share (parameters,
//!   error, input checks, noise stream); each keeps only its engine.
//! - `export` (feature `onnx`): writes ONNX graphs of one estimator call and of the whole
//!   sampler (noise as an input).
//!
//! The network (per call, on input x = (o, o_prev), noisy action y, t = i / T):
//! x_e = -E_x(o), x_prev_e = -E_x(o_prev) (one shared embedding Linear(18,128), LeakyReLU(0.01),
//! Linear(128,128)); y_e = E_y(y) (same shape from 6); t_e = Linear(128,128)(sin(w t));
//! h1 = GELU(BN(fc1[x_e, x_prev_e, y_e, t_e])); h2 = GELU(BN(fc2[h1/1.414, y, t])) + h1/1.414;
//! h3 = GELU(BN(fc3[h2/1.414, y, t])) + h2/1.414; eps = fc4[h3, y, t].

pub mod backend;
mod config;
mod error;
#[cfg(feature = "onnx")]
pub mod export;
mod forward;
mod io;
pub mod layout;
mod model;
pub mod noise;
#[cfg(feature = "onnx")]
pub mod onnx;
mod schedule;

pub use config::{CLOCK_LAG_S, MAX_CLOCK_KNOTS, MAX_INPUT_WIDTH, ModelConfig, PAPER_OBS_DIM};
pub use error::ModelError;
pub use forward::gelu;
pub use io::{CONFIG_METADATA_KEY, WeightDtype, check_model_file, config_path, read_model_file};
pub use model::{BatchNorm, Linear, Model, Normalisation};
pub use schedule::{Schedule, StepCoefficients};
