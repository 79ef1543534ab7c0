//! Behaviour trees: YAML files ([`spec`]) loaded and checked ([`load`]), run on bonsai-bt with
//! halting and working timeouts ([`runtime`]), drawn as Graphviz ([`dot`]).

pub mod dot;
pub mod load;
mod node_error;
pub mod runtime;
pub mod spec;
mod status_log;

pub use load::{NodeDef, NodeKind, TreeDef, load_tree};
pub use node_error::{FailedLeaf, NodeError};
pub use runtime::{TreeRuntime, TreeTick};
pub use status_log::StatusChange;

#[cfg(test)]
mod tests;
