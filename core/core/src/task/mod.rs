//! Tasks: what to run, on which robot, judged how ([`spec`]), loaded and checked ([`load`]).

pub mod load;
pub mod schema;
pub mod spec;

pub use load::{
    LoadOptions, LoadedTask, NOT_CHECKED, Override, OverrideError, load_task, load_task_with_options,
};
pub use spec::TaskSpec;
