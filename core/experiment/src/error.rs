//! The optimiser's error.

use tacdiff_core::runner::RunnerError;
use thiserror::Error;

/// What can stop an optimisation.
#[derive(Debug, Error)]
pub enum ExperimentError {
    /// The tree has no action node of the space's primitive.
    #[error("the task's tree has no `{0}` action to optimise")]
    NoTarget(String),
    /// The tree has no primitive with a known space.
    #[error("the task's tree has no `expert_insert` or `corner_insert` action to optimise")]
    NoSpace,
    /// A dimension's parameter cannot be read or set in the tree.
    #[error("parameter `{param}`: {problem}")]
    Parameter {
        /// The parameter.
        param: String,
        /// What is wrong with it.
        problem: String,
    },
    /// The runner could not run the trials.
    #[error(transparent)]
    Runner(#[from] RunnerError),
    /// A trial could not be run (its runner message).
    #[error("{0}")]
    Trial(String),
    /// A candidate's evaluation failed.
    #[error("evaluating the candidate {values}: {source}")]
    Candidate {
        /// The candidate's values, `label = value`.
        values: String,
        /// Why.
        source: Box<ExperimentError>,
    },
    /// The worker pool could not be built.
    #[error("worker pool: {0}")]
    Pool(#[from] rayon::ThreadPoolBuildError),
    /// CMA-ES refused its options.
    #[error("CMA-ES options: {0}")]
    Options(String),
    /// An evaluation panicked.
    #[error("an evaluation panicked")]
    Panicked,
    /// The values could not be written as YAML.
    #[error("writing the values as YAML: {0}")]
    Yaml(#[from] serde_yaml::Error),
}
