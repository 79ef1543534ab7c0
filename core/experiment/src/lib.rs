//! Black-box optimisation of an expert skill's parameters (the reference's BBO over the 18
//! wiggle parameters), by CMA-ES (crate `cmaes`) over seeded simulated trials.
//!
//! A [`Space`] names the parameters of one primitive of the task's tree (by primitive name) and
//! their ranges; a candidate is a point of the unit cube mapped linearly onto those ranges (values
//! outside are clamped). Its cost is the mean over `seeds` trials of `time / time_limit` for a
//! success and `1 + pose error` for a failure, the pose error being the final distance to the goal
//! divided by the success depth, at most 1 (so every failure costs 1 to 2 and every success less
//! than 1). Candidates of a generation are evaluated in parallel on `jobs` threads.

mod cost;
mod error;
mod optimise;
mod space;
mod tree_values;

pub use cost::{Evaluation, evaluate, trial_cost};
pub use error::ExperimentError;
pub use optimise::{Outcome, Progress, Settings, optimise};
pub use space::{Dimension, Space};
pub use tree_values::{current_values, values_yaml, with_values};
