//! Demonstration recording for tacdiff: expert trials at 1 kHz written as LeRobot v3.0 datasets
//! (Parquet), read back, and plotted.
//!
//! - [`LeRobotWriter`] writes the dataset one episode at a time, crash-safe and resumable.
//! - [`collect`] runs a task's trials on worker threads and writes them in episode order.
//! - [`read_summary`] and [`read_episode`] read a dataset back; [`plot_episode`] draws one.
//!
//! The layout and the columns are described in this crate's `README.md`.
#![warn(missing_docs)]

pub mod chart;
mod collect;
mod error;
mod parquet_io;
mod phase;
mod plot;
mod plot_depth;
mod read;
pub mod schema;
mod stats;
mod writer;

pub use collect::{
    CollectOptions, CollectSummary, EQUIVALENT_PRIMITIVE, EquivalentReference, LabelTreeSpec, Progress,
    collect, equivalent_reference, identity_for, label_tree,
};
pub use error::{RecorderError, Result};
pub use phase::{Phase, phases};
pub use plot::{FontError, plot_episode, plot_frames, register_font};
pub use read::{DatasetSummary, EpisodeFrames, EpisodeSummary, read_episode, read_summary};
pub use stats::FeatureStats;
pub use writer::{
    DatasetIdentity, DatasetMeta, DatasetTotals, EpisodeInput, EpisodeRecord, EquivalentSpec, KV_DATASET,
    KV_EPISODE, KV_EPISODES, LeRobotWriter, MISMATCH_ADVICE, ResumeInfo, STAGING_DIR, data_file_path,
    folder_size, remove_dataset,
};
