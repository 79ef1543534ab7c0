//! Behaviour trees: YAML files ([`spec`]) loaded and checked ([`load`]), run on bonsai-bt with
//! halting and working timeouts ([`runtime`]), drawn as Graphviz ([`dot`]).

pub mod dot;
pub mod load;
pub mod runtime;
pub mod spec;

pub use load::{NodeDef, NodeKind, TreeDef, load_tree};
pub use runtime::{TreeRuntime, TreeTick};

#[cfg(test)]
mod tests;
