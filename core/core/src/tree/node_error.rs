//! A tree stopped because one of its leaves failed: where the leaf is written, which leaf, and
//! the error behind it.

use crate::diag::Diagnostic;
use crate::error::Cause;
use std::error::Error as StdError;
use std::fmt;

/// What kind of leaf failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FailedLeaf {
    /// A compiled or external primitive (an `action`).
    Primitive,
    /// A primitive written as a Rhai script.
    Script,
    /// A `condition` node's Rhai expression.
    Condition,
}

/// A leaf's error, located at the node that failed.
#[derive(Clone, Debug)]
pub struct NodeError {
    /// The node's file position and the message (`tree.yaml:7:5: `push` failed: ...`).
    pub at: Diagnostic,
    /// The kind of leaf.
    pub leaf: FailedLeaf,
    /// The node's label (its primitive's name, `script`, `condition`).
    pub label: String,
    /// The error the leaf returned.
    pub source: Option<Cause>,
}

impl fmt::Display for NodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // The message already ends with the cause's text; `source` keeps it as a value.
        self.at.fmt(f)
    }
}

impl StdError for NodeError {
    fn source(&self) -> Option<&(dyn StdError + 'static)> {
        self.source.as_deref().map(|e| e as &(dyn StdError + 'static))
    }
}
