//! The policy plugin kind: maps the current and previous observation to a feed-forward wrench
//! F_df (the diffusion model, or the expert exposed the same way).

use crate::observation::PolicyInput;
use crate::params::{ParamSpec, Params};
use crate::plugin::PluginError;

/// A policy's output: the feed-forward wrench F_df [N, Nm], as f32 (what models produce).
pub type PolicyOutput = [f32; 6];

/// A policy backend.
pub trait Policy: Send {
    /// Reseeds the policy's random source (diffusion sampling noise), for reproducible trials.
    fn reset(&mut self, seed: u64);
    /// Computes one action from 36 inputs (current observation, then the one 6 ticks back).
    /// May take longer than a tick; the executor runs it on its own thread or in virtual time.
    fn act(&mut self, input: &PolicyInput) -> Result<PolicyOutput, PluginError>;
    /// One action from the 36 inputs and the policy's clock: the seconds since its first call
    /// in the trial (the hand-over to the policy primitive). The executor calls this one. A
    /// policy that takes no clock (the paper's models, the default) ignores it; a model trained
    /// with `tacdiff train --clock` needs it.
    fn act_at(&mut self, input: &PolicyInput, clock_s: f64) -> Result<PolicyOutput, PluginError> {
        let _ = clock_s;
        self.act(input)
    }
}

/// Builds policies of one backend.
pub trait PolicyFactory: Send + Sync {
    /// Backend name used in task files (`policy: {backend: NAME}`).
    fn name(&self) -> &str;
    /// One-line description.
    fn description(&self) -> &str;
    /// Accepted parameters (for example `model`, a path).
    fn params(&self) -> &[ParamSpec];
    /// Whether parameters not in [`Self::params`] are passed through unchecked (external
    /// plugins, which declare none).
    fn open_params(&self) -> bool {
        false
    }
    /// Builds a policy.
    fn create(&self, params: &Params) -> Result<Box<dyn Policy>, PluginError>;
}
