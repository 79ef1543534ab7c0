//! Why a trial ended: one typed reason, shared by every runner and report.

use super::component_error::ComponentError;
use crate::error::Chain;
use crate::safety::{Fault, Violation};
use serde::Serialize;
use std::fmt;

/// Why a trial ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind", content = "detail")]
pub enum EndReason {
    /// The success predicate held.
    Success,
    /// The time limit passed first.
    TimeLimit,
    /// The tree failed.
    TreeFailed,
    /// The tree succeeded but the success predicate did not hold.
    TreeEndedShort,
    /// A safety limit or reflex tripped: the executor stopped the motion.
    SafetyStop(Violation),
    /// A watchdog fired or the world left physical bounds: the executor stopped the motion.
    Fault(Fault),
    /// A primitive, script, policy, filter or the driver failed: which one, and its error.
    Error(ComponentError),
}

impl EndReason {
    /// Whether the executor stopped the trial for safety (a limit or a fault).
    pub fn is_safety_stop(&self) -> bool {
        matches!(self, EndReason::SafetyStop(_) | EndReason::Fault(_))
    }
}

impl fmt::Display for EndReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EndReason::Success => f.write_str("success"),
            EndReason::TimeLimit => f.write_str("time limit"),
            EndReason::TreeFailed => f.write_str("tree failed"),
            EndReason::TreeEndedShort => f.write_str("tree ended short of the goal"),
            EndReason::SafetyStop(v) => write!(f, "safety stop: {v}"),
            EndReason::Fault(x) => write!(f, "fault: {x}"),
            EndReason::Error(e) => write!(f, "error: {}", Chain(e)),
        }
    }
}

/// What was running when a trial ended, so a report can say where it failed, not only why.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct EndContext {
    /// Label of the last leaf that wrote the command (a primitive's name, `script`), if any.
    pub node: Option<String>,
    /// Where that leaf is written: tree file name and key path (`expert-insertion.yaml
    /// root.sequence[1]`).
    pub node_path: Option<String>,
    /// That primitive's sub-phase at the end (`wiggle`, `push`), when it reports one.
    pub phase: Option<String>,
    /// The task's time limit [s].
    pub time_limit_s: f64,
}

impl EndContext {
    /// ` in corner_insert (phase wiggle)`, or `` when no primitive had run.
    pub fn where_text(&self) -> String {
        match (&self.node, &self.phase) {
            (Some(n), Some(p)) => format!(" in {n} (phase {p})"),
            (Some(n), None) => format!(" in {n}"),
            _ => String::new(),
        }
    }
}

impl EndReason {
    /// The short name of the reason's kind, as serialised (`time_limit`, `safety_stop`).
    pub fn kind(&self) -> &'static str {
        match self {
            EndReason::Success => "success",
            EndReason::TimeLimit => "time_limit",
            EndReason::TreeFailed => "tree_failed",
            EndReason::TreeEndedShort => "tree_ended_short",
            EndReason::SafetyStop(_) => "safety_stop",
            EndReason::Fault(_) => "fault",
            EndReason::Error(_) => "error",
        }
    }

    /// The reason with what ended the trial: `time limit 15.0 s in corner_insert (phase
    /// wiggle), depth 0.0040 m`; `success in push_insert (phase push) at 5.912 s, depth 0.0201
    /// m`; `tree failed in wiggle at 7.200 s, depth 0.0100 m`. [`fmt::Display`] stays the bare
    /// reason, which older reports and tests read.
    pub fn describe(&self, ctx: &EndContext, time_s: f64, depth_m: f64) -> String {
        let at = ctx.where_text();
        match self {
            EndReason::TimeLimit => format!("time limit {:.1} s{at}, depth {depth_m:.4} m", ctx.time_limit_s),
            other => format!("{other}{at} at {time_s:.3} s, depth {depth_m:.4} m"),
        }
    }
}
