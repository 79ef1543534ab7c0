//! Why a trial ended: one typed reason, shared by every runner and report.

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
    /// A primitive, script, policy, filter or the driver failed; the message says which.
    Error(String),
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
            EndReason::Error(m) => write!(f, "error: {m}"),
        }
    }
}
