//! What a dataset is ([`DatasetIdentity`]) and how to write it ([`DatasetMeta`]); another
//! identity in a folder is refused, with the differences in words.

use serde::{Deserialize, Serialize};

/// What the `action.equivalent` column is expressed against: the policy primitive of the
/// policy tree the dataset is collected for, with the impedance its command sets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EquivalentSpec {
    /// The policy tree file, as given to `collect --equivalent-for`.
    pub policy_tree: String,
    /// The primitive (its name; `policy_insert`).
    pub primitive: String,
    /// Its parameters as checked by the tree loader (JSON object).
    pub params: serde_json::Value,
    /// Diagonal of the stiffness K_p its command sets [N/m, Nm/rad].
    pub stiffness: [f64; 6],
    /// Diagonal of the damping its command sets [N s/m, Nm s/rad].
    pub damping: [f64; 6],
    /// The tree whose command the column expresses when it is not the executed one (`collect
    /// --labels-from`: the task's tree drove, this one was ticked beside it on the same
    /// states); `None`: the executed command. Absent in datasets written before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub labels_from: Option<String>,
}

/// What a dataset is: reopening a folder with another identity is refused.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DatasetIdentity {
    /// The task string (`meta/tasks.parquet`).
    pub task: String,
    /// `robot_type` in `meta/info.json` (the driver plugin's name).
    pub robot_type: String,
    /// Frames per second.
    pub fps: u32,
    /// Episode k ran from seed `base_seed + k`.
    pub base_seed: u64,
    /// A hash of the task's settings (overrides applied): resuming with other settings is refused.
    pub fingerprint: String,
    /// The reference of the `action.equivalent` column; `None`: no such column. Absent in the
    /// footers of datasets written before it, which read as `None`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub equivalent: Option<EquivalentSpec>,
    /// The random wrench added to the executed command while recording (`collect --disturb`);
    /// `None`: none. The `action.equivalent` labels are the undisturbed command.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub disturbance: Option<tacdiff_core::executor::DisturbanceSpec>,
    /// The schema version of the data files ([`schema::SCHEMA_VERSION`]): a dataset of an older
    /// version (whose footers lack this field, read as 2) is not continued with newer columns.
    #[serde(default = "schema_version_before_it_was_stored")]
    pub schema_version: u64,
}

fn schema_version_before_it_was_stored() -> u64 {
    2
}

impl DatasetIdentity {
    /// What differs between a stored identity (`self`) and the one a run would write, in words.
    pub fn differences(&self, now: &DatasetIdentity) -> String {
        let mut d = Vec::new();
        if self.task != now.task {
            d.push(format!("task `{}`, now `{}`", self.task, now.task));
        }
        if self.robot_type != now.robot_type {
            d.push(format!("driver `{}`, now `{}`", self.robot_type, now.robot_type));
        }
        if self.fps != now.fps {
            d.push(format!("{} frames/s, now {}", self.fps, now.fps));
        }
        if self.base_seed != now.base_seed {
            d.push(format!("base seed {}, now {}", self.base_seed, now.base_seed));
        }
        if self.fingerprint != now.fingerprint {
            d.push(format!(
                "settings {}, now {} (the task with its --set overrides, or the tree file, changed)",
                self.fingerprint, now.fingerprint
            ));
        }
        if self.schema_version != now.schema_version {
            d.push(format!("schema version {}, now {}", self.schema_version, now.schema_version));
        }
        if self.equivalent != now.equivalent {
            let words = |e: &Option<EquivalentSpec>| {
                e.as_ref().map_or("no equivalent action".to_string(), |e| {
                    let by = e.labels_from.as_ref().map_or(String::new(), |t| format!(", labelled by {t}"));
                    format!("equivalent action for {} (K {:?}{by})", e.policy_tree, e.stiffness)
                })
            };
            d.push(format!("{}, now {}", words(&self.equivalent), words(&now.equivalent)));
        }
        if self.disturbance != now.disturbance {
            let words = |d: &Option<tacdiff_core::executor::DisturbanceSpec>| {
                d.as_ref().map_or("no disturbance".to_string(), |d| {
                    format!("disturbance {:?} every {} s", d.amplitude, d.period_s)
                })
            };
            d.push(format!("{}, now {}", words(&self.disturbance), words(&now.disturbance)));
        }
        d.join("; ")
    }
}

/// What to do about a folder that holds a dataset of other settings.
pub const MISMATCH_ADVICE: &str = "rerun with the same task and --set values to continue it, pass --restart to delete it and start \
     over, or give another --out";

/// How to write a dataset.
#[derive(Clone, Debug)]
pub struct DatasetMeta {
    /// What the dataset is.
    pub identity: DatasetIdentity,
    /// Close a data file and start the next one past this size [MiB].
    pub data_file_size_mb: f64,
}
