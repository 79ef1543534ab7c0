//! Tasks: what to run, on which robot, judged how ([`spec`]), loaded and checked ([`load`]).

pub mod load;
pub mod schema;
pub mod spec;

pub use load::{LoadedTask, Override, load_task};
pub use spec::TaskSpec;
