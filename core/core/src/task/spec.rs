//! The YAML form of a task: which driver, object, hole, tree, policy and filter; when it
//! succeeds; how long it may take; what to record.

use crate::safety::SafetyLimits;
use crate::safety::inject::FaultSpec;
use crate::success::SuccessSpec;
use serde::{Deserialize, Serialize};
use serde_yaml::Mapping;
use std::collections::BTreeMap;

/// A task file.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TaskSpec {
    /// A name for logs.
    #[serde(default)]
    pub name: Option<String>,
    /// What it does.
    #[serde(default)]
    pub description: Option<String>,
    /// The robot driver.
    pub driver: PluginRef,
    /// The object file (peg and hole geometry), relative to the task file; read by simulators.
    #[serde(default)]
    pub object: Option<String>,
    /// The nominal hole frame in the robot base frame.
    pub hole: HoleSpec,
    /// The tree file, relative to the task file.
    pub tree: String,
    /// The policy backend, for trees that use `policy_insert`.
    #[serde(default)]
    pub policy: Option<PolicySpec>,
    /// The feed-forward filter (default: the paper's `ds`).
    #[serde(default = "default_filter")]
    pub filter: PluginRef,
    /// When a trial succeeds.
    pub success: SuccessSpec,
    /// Time limit per trial [s].
    #[serde(default = "default_time_limit")]
    pub time_limit_s: f64,
    /// Base seed; trial k uses seed + k.
    #[serde(default)]
    pub seed: u64,
    /// Number of trials `tacdiff run` does by default.
    #[serde(default = "default_trials")]
    pub trials: u32,
    /// What to record.
    #[serde(default)]
    pub record: RecordSpec,
    /// Named constants for `= expr` parameters.
    #[serde(default)]
    pub vars: BTreeMap<String, f64>,
    /// External plugin libraries to load, relative to the task file.
    #[serde(default)]
    pub plugins: Vec<String>,
    /// Cartesian limits, reflexes and watchdogs (defaults: [`SafetyLimits::default`]).
    #[serde(default, skip_serializing_if = "is_default_safety")]
    pub safety: SafetyLimits,
    /// Faults to inject, for testing the safety layer.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<FaultSpec>,
}

fn is_default_safety(s: &SafetyLimits) -> bool {
    *s == SafetyLimits::default()
}

/// A plugin and its parameters.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PluginRef {
    /// Plugin name (`tacdiff plugins` lists them).
    pub plugin: String,
    /// Its parameters.
    #[serde(default)]
    pub params: Mapping,
}

/// The nominal hole frame: origin at the centre of the hole's entry, z pointing into the hole.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct HoleSpec {
    /// Position in the base frame [m].
    pub position_m: [f64; 3],
    /// Roll, pitch, yaw of the frame (extrinsic x-y-z) [rad]. The default points z down: a hole
    /// in a table, entered from above.
    #[serde(default = "default_rpy")]
    pub rpy_rad: [f64; 3],
}

/// The policy backend of a task.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PolicySpec {
    /// Backend name: `expert`, `onnx`, `torch`, `native`, or an external plugin's.
    pub backend: String,
    /// Backend parameters (for example `model`, a path relative to the task file).
    #[serde(default)]
    pub params: Mapping,
    /// Inference rate in virtual time [Hz]; absent: the measured inference time is used.
    #[serde(default)]
    pub rate_hz: Option<f64>,
}

/// What to record.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RecordSpec {
    /// Keep a per-tick trace of every trial (observation, feed-forward, primitive, depth).
    #[serde(default)]
    pub trace: bool,
    /// Where `tacdiff run` writes trace CSVs, relative to the task file (with `trace: true`).
    #[serde(default)]
    pub out: Option<String>,
}

fn default_filter() -> PluginRef {
    PluginRef { plugin: "ds".into(), params: Mapping::new() }
}

fn default_time_limit() -> f64 {
    15.0
}

fn default_trials() -> u32 {
    1
}

fn default_rpy() -> [f64; 3] {
    [std::f64::consts::PI, 0.0, 0.0]
}
