//! The footer keys and the records of episodes: one stored, one to store, what reopening
//! found, the totals.

use crate::stats::FeatureStats;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;
use tacdiff_core::executor::Trace;

/// Footer key: the dataset's identity ([`DatasetIdentity`] as JSON), in every file written.
pub const KV_DATASET: &str = "tacdiff.dataset";
/// Footer key of a data file: its episodes ([`EpisodeRecord`]s as a JSON list).
pub const KV_EPISODES: &str = "tacdiff.episodes";
/// Footer key of a staging file: its episode ([`EpisodeRecord`] as JSON).
pub const KV_EPISODE: &str = "tacdiff.episode";

/// One episode as stored: where it lies and how it went.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// Episode number (0, 1, ...).
    pub episode_index: u64,
    /// Seed the trial ran from.
    pub seed: u64,
    /// Whether the trial succeeded.
    pub success: bool,
    /// Why the trial ended.
    pub reason: String,
    /// Frames (control ticks).
    pub length: u64,
    /// Trial time [s].
    pub duration_s: f64,
    /// Chunk of the data file.
    pub chunk_index: u64,
    /// Data file inside the chunk.
    pub file_index: u64,
    /// `index` of the first frame.
    pub from_index: u64,
    /// One past the `index` of the last frame.
    pub to_index: u64,
    /// Statistics of the numeric features over this episode.
    pub stats: BTreeMap<String, FeatureStats>,
}

/// One finished trial to store.
#[derive(Clone, Copy, Debug)]
pub struct EpisodeInput<'a> {
    /// The trial's per-tick trace (with its leaf labels).
    pub trace: &'a Trace,
    /// Seed the trial ran from.
    pub seed: u64,
    /// Whether it succeeded (failed episodes are kept, marked false).
    pub success: bool,
    /// Why it ended, in words.
    pub reason: &'a str,
    /// Trial time [s].
    pub duration_s: f64,
}

/// What reopening a folder found.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ResumeInfo {
    /// Episodes found in closed data files.
    pub from_data_files: u64,
    /// Episodes recovered from staging files.
    pub from_staging: u64,
    /// Leftovers removed: partial `.tmp` files and staging files out of sequence or unreadable.
    pub removed: Vec<PathBuf>,
}

/// Totals of a finished dataset.
#[derive(Clone, Debug, PartialEq)]
pub struct DatasetTotals {
    /// Episodes.
    pub episodes: u64,
    /// Frames.
    pub frames: u64,
    /// Successful episodes.
    pub successes: u64,
    /// Size of the dataset folder [bytes].
    pub bytes: u64,
}
