//! Errors of the model definition, its files and its sampler.

use thiserror::Error;

/// Anything that can go wrong building, loading, saving or running a model.
#[derive(Debug, Error)]
pub enum ModelError {
    /// The configuration is inconsistent or outside what the network supports.
    #[error("invalid model config: {0}")]
    Config(String),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The config JSON could not be parsed.
    #[error("{path}: bad model config JSON: {reason}")]
    ConfigJson {
        /// The file (or `<metadata>`).
        path: String,
        /// Why.
        reason: String,
    },
    /// The weight file is not a valid safetensors file.
    #[error("{path}: not a valid safetensors file: {reason}")]
    Corrupt {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
    /// A required weight is absent.
    #[error("weight `{0}` is missing from the model file")]
    MissingWeight(String),
    /// A weight has the wrong shape for the config.
    #[error("weight `{name}` has shape {found:?}, the config needs {expected:?}")]
    Shape {
        /// The tensor.
        name: String,
        /// Its shape in the file.
        found: Vec<usize>,
        /// The shape the config implies.
        expected: Vec<usize>,
    },
    /// A weight is stored with an unsupported element type.
    #[error("weight `{name}` has element type {dtype}, only F32 and F16 are supported")]
    Dtype {
        /// The tensor.
        name: String,
        /// Its element type.
        dtype: String,
    },
    /// A weight holds NaN or infinity.
    #[error("weight `{0}` contains non-finite values")]
    NonFinite(String),
    /// The observation (or other runtime input) is unusable.
    #[error("invalid input: {0}")]
    Input(String),
    /// The ONNX file could not be interpreted.
    #[error("{path}: {reason}")]
    Onnx {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
}
