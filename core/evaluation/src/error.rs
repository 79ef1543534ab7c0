//! Errors of the evaluation grid.

use std::path::PathBuf;
use tacdiff_core::diag::Diagnostics;

/// What went wrong.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The config (or a task it names) is invalid: `FILE:LINE:COL: message` lines.
    #[error("{0}")]
    Invalid(Diagnostics),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The output folder holds results of another config.
    #[error(
        "{dir} holds results of another config (hash {found}, this config {expected}); pass --restart to delete them and start over, or use another --out"
    )]
    OtherConfig {
        /// The folder.
        dir: PathBuf,
        /// Hash stored there.
        found: String,
        /// Hash of this config.
        expected: String,
    },
    /// Shards to merge come from different configs.
    #[error("{dir}: config hash {found} differs from {expected} of {first}; only shards of one config merge")]
    MergeMismatch {
        /// The differing folder.
        dir: PathBuf,
        /// Its hash.
        found: String,
        /// The first folder.
        first: PathBuf,
        /// Its hash.
        expected: String,
    },
    /// A stored file is not what this version writes.
    #[error("{path}: {message}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The trial runner could not run.
    #[error("{0}")]
    Runner(#[from] tacdiff_core::runner::RunnerError),
    /// A plot could not be drawn.
    #[error("plot {path}: {message}")]
    Plot {
        /// The PNG.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// A bad argument (`--shard`).
    #[error("{0}")]
    Argument(String),
}

impl EvalError {
    /// An I/O error at `path`.
    pub fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> EvalError {
        let path = path.into();
        move |source| EvalError::Io { path, source }
    }
}
