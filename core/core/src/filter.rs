//! The filter plugin kind: turns the policy's low-rate output F_df into the 1 kHz feed-forward
//! wrench F_ff (the paper's Section III-D).

use crate::error::PluginError;
use crate::params::{ParamSpec, Params};
use crate::spatial::Wrench;

/// A feed-forward filter, stepped once per 1 ms control tick.
pub trait Filter: Send {
    /// Output starts at `initial` with zero rate (F_ff = initial, F_ff' = 0).
    fn reset(&mut self, initial: &Wrench);
    /// One tick towards `target` (the latest F_df); returns F_ff. Must not allocate.
    fn step(&mut self, target: &Wrench) -> Result<Wrench, PluginError>;
}

/// Builds filters of one kind.
pub trait FilterFactory: Send + Sync {
    /// Name used in task files (`filter: {plugin: NAME}`).
    fn name(&self) -> &str;
    /// One-line description.
    fn description(&self) -> &str;
    /// Accepted parameters.
    fn params(&self) -> &[ParamSpec];
    /// Whether parameters not in [`Self::params`] are passed through unchecked (external
    /// plugins, which declare none).
    fn open_params(&self) -> bool {
        false
    }
    /// Builds a filter.
    fn create(&self, params: &Params) -> Result<Box<dyn Filter>, PluginError>;
}
