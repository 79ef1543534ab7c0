//! Errors of the recorder. Each names the file or folder it is about.

use std::path::{Path, PathBuf};

/// What can go wrong while writing, reading or plotting a dataset.
#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    /// A file or folder could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A Parquet file could not be read or written.
    #[error("{}: parquet: {source}", path.display())]
    Parquet {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: parquet::errors::ParquetError,
    },
    /// An Arrow array or record batch could not be built.
    #[error("{}: arrow: {source}", path.display())]
    Arrow {
        /// The file the batch was for.
        path: PathBuf,
        /// The cause.
        source: arrow_schema::ArrowError,
    },
    /// A JSON file or a JSON metadata entry could not be read or written.
    #[error("{}: json: {source}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: serde_json::Error,
    },
    /// The folder is not a dataset this crate can read, or a file in it is not as expected.
    #[error("{}: {message}", path.display())]
    Invalid {
        /// The file or folder.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The folder holds a dataset recorded from another task or with other settings.
    #[error("{}: {message}", path.display())]
    Mismatch {
        /// The dataset folder.
        path: PathBuf,
        /// What differs.
        message: String,
    },
    /// An executor could not be built or a trial could not start.
    #[error("{}: {message}", path.display())]
    Task {
        /// The task file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// Drawing the plot failed.
    #[error("{}: plot: {message}", path.display())]
    Plot {
        /// The image file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

/// The recorder's result type.
pub type Result<T, E = RecorderError> = std::result::Result<T, E>;

pub(crate) fn io(path: &Path) -> impl FnOnce(std::io::Error) -> RecorderError + '_ {
    move |source| RecorderError::Io { path: path.to_path_buf(), source }
}

pub(crate) fn pq(path: &Path) -> impl FnOnce(parquet::errors::ParquetError) -> RecorderError + '_ {
    move |source| RecorderError::Parquet { path: path.to_path_buf(), source }
}

pub(crate) fn arrow(path: &Path) -> impl FnOnce(arrow_schema::ArrowError) -> RecorderError + '_ {
    move |source| RecorderError::Arrow { path: path.to_path_buf(), source }
}

pub(crate) fn json(path: &Path) -> impl FnOnce(serde_json::Error) -> RecorderError + '_ {
    move |source| RecorderError::Json { path: path.to_path_buf(), source }
}

pub(crate) fn invalid(path: &Path, message: impl Into<String>) -> RecorderError {
    RecorderError::Invalid { path: path.to_path_buf(), message: message.into() }
}
