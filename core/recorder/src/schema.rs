//! The dataset's columns: names, Arrow types and the `features` entry of `meta/info.json`.

use arrow_schema::{DataType, Field, Schema, SchemaRef};
use serde_json::{Value, json};
use std::sync::Arc;
use tacdiff_core::observation::{OBSERVATION_LEN, POSE_LEN};

/// LeRobot's layout version this crate writes.
pub const CODEBASE_VERSION: &str = "v3.0";
/// Frames per second: one frame per 1 kHz control tick.
pub const FPS: u32 = 1000;
/// Data files per chunk folder.
pub const CHUNKS_SIZE: u64 = 1000;
/// Default size at which a data file is closed and the next one started [MiB].
pub const DATA_FILE_SIZE_MB: f64 = 100.0;
/// Where the data files lie, as `meta/info.json` states it.
pub const DATA_PATH: &str = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet";
/// The number of action values.
pub const ACTION_LEN: usize = 6;

/// Key of `meta/info.json` holding the version of this crate's own schema (columns and
/// metadata beyond LeRobot's layout). A dataset without it is version 1.
pub const SCHEMA_VERSION_KEY: &str = "tacdiff_schema_version";
/// The schema version written. Versions:
/// - 1: `observation.state`, `action` (F_ff), the bookkeeping columns, `primitive`, `phase`.
/// - 2: `tacdiff_schema_version` itself, and the optional column `action.equivalent` (a_eq)
///   described by the `tacdiff_equivalent` entry of `meta/info.json`.
/// - 3: `observation.pose`, the TCP pose in the nominal hole frame (not in the paper's
///   observation; what a model trained with `--pose` takes, and what a viewer draws).
///
/// A later column is added the same way: a new version, written here and checked on read.
pub const SCHEMA_VERSION: u64 = 3;
/// Key of `meta/info.json` describing the `action.equivalent` column (policy tree, primitive,
/// its stiffness and damping); absent when the dataset has no such column.
pub const EQUIVALENT_KEY: &str = "tacdiff_equivalent";
/// The `meta/info.json` entry naming the disturbance added while recording (`collect --disturb`).
pub const DISTURBANCE_KEY: &str = "tacdiff_disturbance";

/// Names of the 18 observation values, in the reference order.
pub const OBSERVATION_NAMES: [&str; OBSERVATION_LEN] = [
    "f_ext_x",
    "f_ext_y",
    "f_ext_z",
    "tau_ext_x",
    "tau_ext_y",
    "tau_ext_z",
    "f_in_x",
    "f_in_y",
    "f_in_z",
    "tau_in_x",
    "tau_in_y",
    "tau_in_z",
    "v_x",
    "v_y",
    "v_z",
    "omega_x",
    "omega_y",
    "omega_z",
];

/// Names of the 6 pose values: the TCP position [m] and rotation vector [rad] in the nominal
/// hole frame.
pub const POSE_NAMES: [&str; POSE_LEN] = ["x", "y", "z", "rx", "ry", "rz"];

/// Names of the 6 action values (the feed-forward wrench, TCP frame).
pub const ACTION_NAMES: [&str; ACTION_LEN] = ["f_x", "f_y", "f_z", "tau_x", "tau_y", "tau_z"];

/// Column names of the data files.
pub mod col {
    /// Observation, fixed-size list of 18 float32.
    pub const STATE: &str = "observation.state";
    /// The TCP pose in the task's nominal hole frame (schema version 3), fixed-size list of 6
    /// float32: position [m], rotation vector [rad].
    pub const POSE: &str = "observation.pose";
    /// Action, fixed-size list of 6 float32: the feed-forward wrench F_ff the expert commanded
    /// (TCP frame).
    pub const ACTION: &str = "action";
    /// The equivalent action a_eq, fixed-size list of 6 float32 (schema version 2, only in a
    /// dataset collected with a reference): a_eq = R_tcp^T (F_cmd - F_ref), F_cmd the whole
    /// Cartesian wrench the expert sent (its feed-forward included, base frame), F_ref the
    /// spring-damper wrench of the policy primitive's own command (set-point, stiffness,
    /// damping) with zero feed-forward. A policy outputting a_eq under that primitive sends
    /// the expert's wrench.
    pub const ACTION_EQUIVALENT: &str = "action.equivalent";
    /// Time since the episode's start [s], float32.
    pub const TIMESTAMP: &str = "timestamp";
    /// Frame number inside the episode, int64.
    pub const FRAME_INDEX: &str = "frame_index";
    /// Episode number, int64.
    pub const EPISODE_INDEX: &str = "episode_index";
    /// Frame number in the whole dataset, int64.
    pub const INDEX: &str = "index";
    /// Row of `meta/tasks.parquet`, int64.
    pub const TASK_INDEX: &str = "task_index";
    /// Whether the episode succeeded (same value on every row of an episode), bool.
    pub const SUCCESS: &str = "episode.success";
    /// Label of the primitive active at this tick, string.
    pub const PRIMITIVE: &str = "primitive";
    /// The active primitive's sub-phase at this tick (`wiggle`, `push`), or its label when it
    /// reports none, string.
    pub const PHASE: &str = "phase";
}

fn fixed_list(n: usize) -> DataType {
    DataType::FixedSizeList(Arc::new(Field::new("item", DataType::Float32, true)), n as i32)
}

/// The Arrow schema of the data files (fields nullable, as pyarrow and pandas write them; no
/// value is ever null); `equivalent` adds the `action.equivalent` column after `action`.
pub fn data_schema(equivalent: bool) -> SchemaRef {
    let mut fields = vec![
        Field::new(col::STATE, fixed_list(OBSERVATION_LEN), true),
        Field::new(col::POSE, fixed_list(POSE_LEN), true),
        Field::new(col::ACTION, fixed_list(ACTION_LEN), true),
    ];
    if equivalent {
        fields.push(Field::new(col::ACTION_EQUIVALENT, fixed_list(ACTION_LEN), true));
    }
    fields.extend([
        Field::new(col::TIMESTAMP, DataType::Float32, true),
        Field::new(col::FRAME_INDEX, DataType::Int64, true),
        Field::new(col::EPISODE_INDEX, DataType::Int64, true),
        Field::new(col::INDEX, DataType::Int64, true),
        Field::new(col::TASK_INDEX, DataType::Int64, true),
        Field::new(col::SUCCESS, DataType::Boolean, true),
        Field::new(col::PRIMITIVE, DataType::Utf8, true),
        Field::new(col::PHASE, DataType::Utf8, true),
    ]);
    Arc::new(Schema::new(fields))
}

/// The `features` object of `meta/info.json` (with `action.equivalent` when `equivalent`).
pub fn features_json(equivalent: bool) -> Value {
    let scalar = |dtype: &str| json!({"dtype": dtype, "shape": [1], "names": null});
    let mut v = features_base(scalar);
    if equivalent && let Some(m) = v.as_object_mut() {
        m.insert(
            col::ACTION_EQUIVALENT.to_string(),
            json!({"dtype": "float32", "shape": [ACTION_LEN], "names": ACTION_NAMES}),
        );
    }
    v
}

fn features_base(scalar: impl Fn(&str) -> Value) -> Value {
    json!({
        col::STATE: {"dtype": "float32", "shape": [OBSERVATION_LEN], "names": OBSERVATION_NAMES},
        col::POSE: {"dtype": "float32", "shape": [POSE_LEN], "names": POSE_NAMES},
        col::ACTION: {"dtype": "float32", "shape": [ACTION_LEN], "names": ACTION_NAMES},
        col::TIMESTAMP: scalar("float32"),
        col::FRAME_INDEX: scalar("int64"),
        col::EPISODE_INDEX: scalar("int64"),
        col::INDEX: scalar("int64"),
        col::TASK_INDEX: scalar("int64"),
        col::SUCCESS: scalar("bool"),
        col::PRIMITIVE: scalar("string"),
        col::PHASE: scalar("string"),
    })
}

/// Numeric features that `meta/stats.json` describes, with their widths (and
/// `action.equivalent`, 6 wide, where the dataset has it).
pub const STATS_FEATURES: [(&str, usize); 8] = [
    (col::STATE, OBSERVATION_LEN),
    (col::POSE, POSE_LEN),
    (col::ACTION, ACTION_LEN),
    (col::TIMESTAMP, 1),
    (col::FRAME_INDEX, 1),
    (col::EPISODE_INDEX, 1),
    (col::INDEX, 1),
    (col::TASK_INDEX, 1),
];

/// Column names of `meta/episodes/chunk-000/file-000.parquet`.
pub mod ep_col {
    /// Episode number, int64.
    pub const EPISODE_INDEX: &str = "episode_index";
    /// The episode's task strings, list of string.
    pub const TASKS: &str = "tasks";
    /// Frames, int64.
    pub const LENGTH: &str = "length";
    /// Chunk of the data file holding the episode, int64.
    pub const DATA_CHUNK: &str = "data/chunk_index";
    /// Data file holding the episode, int64.
    pub const DATA_FILE: &str = "data/file_index";
    /// First frame's `index`, int64.
    pub const FROM: &str = "dataset_from_index";
    /// One past the last frame's `index`, int64.
    pub const TO: &str = "dataset_to_index";
    /// Chunk of the episodes file, int64.
    pub const META_CHUNK: &str = "meta/episodes/chunk_index";
    /// Episodes file, int64.
    pub const META_FILE: &str = "meta/episodes/file_index";
    /// Whether the episode succeeded, bool.
    pub const SUCCESS: &str = "success";
    /// Seed the trial ran from, uint64.
    pub const SEED: &str = "seed";
    /// Why the trial ended, string.
    pub const REASON: &str = "reason";
    /// Trial time [s], float64.
    pub const DURATION: &str = "duration_s";
}

/// The Arrow schema of the episodes file.
pub fn episodes_schema() -> SchemaRef {
    Arc::new(Schema::new(vec![
        Field::new(ep_col::EPISODE_INDEX, DataType::Int64, true),
        Field::new(ep_col::TASKS, DataType::List(Arc::new(Field::new("item", DataType::Utf8, true))), true),
        Field::new(ep_col::LENGTH, DataType::Int64, true),
        Field::new(ep_col::DATA_CHUNK, DataType::Int64, true),
        Field::new(ep_col::DATA_FILE, DataType::Int64, true),
        Field::new(ep_col::FROM, DataType::Int64, true),
        Field::new(ep_col::TO, DataType::Int64, true),
        Field::new(ep_col::META_CHUNK, DataType::Int64, true),
        Field::new(ep_col::META_FILE, DataType::Int64, true),
        Field::new(ep_col::SUCCESS, DataType::Boolean, true),
        Field::new(ep_col::SEED, DataType::UInt64, true),
        Field::new(ep_col::REASON, DataType::Utf8, true),
        Field::new(ep_col::DURATION, DataType::Float64, true),
    ]))
}
