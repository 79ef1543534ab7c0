//! What the three sampler backends (`native`, `onnx`, `torch`) share, so that each keeps only
//! its engine:
//!
//! - [`params`]: the parameters every backend declares (`model`, `seed`, `threads`) as typed
//!   constants, and their checked reads;
//! - [`BackendError`]: one error for the shared failures (options, model, widths, non-finite
//!   actions), generic over the engine's own error, which it keeps as its source;
//! - [`io`]: the checks on what goes in (observation, noise) and comes out (six finite values);
//! - [`NoiseStream`]: the seeded noise each action consumes, drawn by the one generator of
//!   [`crate::noise`] (the backends' agreement contract: same seed, same noise).

mod error;
pub mod io;
mod noise_stream;
pub mod params;

pub use error::{BackendError, EngineError};
pub use noise_stream::NoiseStream;

/// An engine that never fails, for the tests of the shared layer.
#[cfg(test)]
#[derive(Debug, thiserror::Error)]
#[error("engine")]
pub(crate) struct NoEngine;

#[cfg(test)]
impl EngineError for NoEngine {}
