//! `tacdiff experiment`: the paper's evaluation as one resumable, shardable grid.
//!
//! A config ([`config`]) names policies (task files with overrides), objects, seeded hole poses
//! and trials per pose; [`grid`] expands it into cells and trial units and slices them into
//! shards; [`run`] runs a shard's missing units through the one trial runner
//! ([`tacdiff_core::runner`]) and stores each finished trial atomically ([`store`]); [`report`]
//! and [`plots`] turn the stored trials into `report.md`, `results.csv` and PNGs.

pub mod config;
pub mod error;
pub mod filter_trial;
pub mod grid;
pub mod outputs;
pub mod paper;
pub mod plots;
pub mod report;
pub mod run;
pub mod stats;
pub mod store;

pub use config::{ExperimentConfig, load_config};
pub use error::EvalError;
pub use grid::{Cell, Grid, Shard};
pub use run::{Progress, RunOptions, RunSummary, run_experiment};
pub use store::{Meta, TrialRecord};
