//! The YAML form of a tree, as written by integrators.
//!
//! ```yaml
//! name: insertion
//! root:
//!   sequence:
//!     - subtree: approach-contact.yaml
//!     - timeout:
//!         seconds: 10
//!         child:
//!           reactive_fallback:
//!             - condition: "depth() > 0.028"
//!             - action: {primitive: push_insert, params: {force_n: 10}}
//! ```
//!
//! Each node is a one-key mapping naming its type (serde_yaml's singleton-map form).

use serde::Deserialize;
use serde_yaml::Mapping;

/// A tree file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TreeFile {
    /// A name for logs and graphs.
    #[serde(default)]
    pub name: Option<String>,
    /// What the tree does.
    #[serde(default)]
    pub description: Option<String>,
    /// The root node.
    #[serde(with = "serde_yaml::with::singleton_map_recursive")]
    pub root: TreeNode,
}

/// How a parallel node combines its children.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ParallelPolicy {
    /// Succeeds when all children succeed; fails as soon as one fails.
    All,
    /// Succeeds as soon as one child succeeds; fails when all fail.
    Any,
}

/// One node.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum TreeNode {
    /// Children in order; fails at the first failure; resumes at the running child.
    Sequence(Vec<TreeNode>),
    /// Children in order until one succeeds (also spelled `select`).
    #[serde(alias = "select")]
    Fallback(Vec<TreeNode>),
    /// A sequence that re-checks earlier children every tick; a running child keeps running
    /// while they hold, and is halted when one of them fails.
    ReactiveSequence(Vec<TreeNode>),
    /// A fallback that re-tries earlier children every tick; a later running child is halted
    /// when an earlier one succeeds.
    #[serde(alias = "reactive_select")]
    ReactiveFallback(Vec<TreeNode>),
    /// All children ticked every cycle.
    Parallel {
        /// `all` or `any`.
        policy: ParallelPolicy,
        /// The children.
        children: Vec<TreeNode>,
    },
    /// Fails (halting its child) if the child runs longer than `seconds`.
    Timeout {
        /// Limit [s].
        seconds: f64,
        /// The child.
        child: Box<TreeNode>,
    },
    /// Restarts a failing child up to `attempts` tries in all.
    Retry {
        /// Total number of tries.
        attempts: u32,
        /// The child.
        child: Box<TreeNode>,
    },
    /// Swaps success and failure.
    Invert(Box<TreeNode>),
    /// Turns failure into success.
    AlwaysSucceed(Box<TreeNode>),
    /// Succeeds after `seconds` (the robot holds its last command meanwhile).
    Wait {
        /// Duration [s].
        seconds: f64,
    },
    /// A Rhai expression returning a bool: success when true, failure when false.
    Condition(String),
    /// A primitive.
    Action(ActionSpec),
    /// A primitive written in Rhai.
    Script(ScriptSpec),
    /// Another tree file, inlined (path relative to this file).
    Subtree(String),
}

/// An action node.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionSpec {
    /// Primitive name (`tacdiff primitives` lists them).
    pub primitive: String,
    /// Its parameters.
    #[serde(default)]
    pub params: Mapping,
    /// A label for logs and recordings (default: the primitive name).
    #[serde(default)]
    pub name: Option<String>,
}

/// A script node.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScriptSpec {
    /// The `.rhai` file, relative to the tree file.
    pub file: String,
    /// Passed to the script's functions as the map `p`.
    #[serde(default)]
    pub params: Mapping,
    /// A label (default: the file stem).
    #[serde(default)]
    pub name: Option<String>,
}

impl TreeNode {
    /// The YAML key of this node type.
    pub fn type_name(&self) -> &'static str {
        match self {
            Self::Sequence(_) => "sequence",
            Self::Fallback(_) => "fallback",
            Self::ReactiveSequence(_) => "reactive_sequence",
            Self::ReactiveFallback(_) => "reactive_fallback",
            Self::Parallel { .. } => "parallel",
            Self::Timeout { .. } => "timeout",
            Self::Retry { .. } => "retry",
            Self::Invert(_) => "invert",
            Self::AlwaysSucceed(_) => "always_succeed",
            Self::Wait { .. } => "wait",
            Self::Condition(_) => "condition",
            Self::Action(_) => "action",
            Self::Script(_) => "script",
            Self::Subtree(_) => "subtree",
        }
    }
}
