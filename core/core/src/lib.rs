//! tacdiff's framework: the boxes of the paper's Figure 1 (observation, policy, filter, executor,
//! driver) and what surrounds them (tree, script, task, plugin, recorder).
//!
//! Data flows one way each 1 ms tick: driver state -> observation -> tree and policy -> filter ->
//! control law -> driver command. See `doc/design.md` at the repository root.
#![warn(missing_docs)]

pub mod command;
pub mod driver;
pub mod filter;
pub mod observation;
pub mod params;
pub mod plugin;
pub mod policy;
pub mod primitive;
pub mod robot;
pub mod spatial;

pub use nalgebra;
pub mod control_law;
pub mod delay;
pub mod diag;
pub mod error;
pub mod executor;
pub mod files;
pub mod runner;
pub mod safety;
pub mod script;
pub mod stop;
pub mod success;
pub mod task;
pub mod timing;
pub mod tree;
