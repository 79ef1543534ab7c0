//! The policy plugin kind: maps the current and previous observation to a feed-forward wrench
//! F_df (the diffusion model, or the expert exposed the same way).

use crate::error::PluginError;
use crate::observation::{POSE_LEN, PolicyInput};
use crate::params::{ParamSpec, Params};

/// A policy's output: the feed-forward wrench F_df [N, Nm], as f32 (what models produce).
pub type PolicyOutput = [f32; 6];

/// What the executor knows beside the paper's 36 inputs, for models that take more (opt-in
/// model configurations; the paper's models ignore it).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PolicyContext {
    /// The policy's clock: seconds since its first call after the hand-over (the first tick
    /// of a run of ticks in which a primitive asks for the policy; a retried `policy_insert`
    /// behind `approach` and `contact` starts it again) [s]. The previous observation is `PREVIOUS_OFFSET` ticks older.
    pub clock_s: f64,
    /// The TCP pose in the nominal hole frame at the current observation (position [m],
    /// rotation vector [rad]).
    pub pose: [f32; POSE_LEN],
    /// The same, at the previous observation (`PREVIOUS_OFFSET` ticks back).
    pub pose_prev: [f32; POSE_LEN],
    /// The control tick of the current observation, counted from the trial's first policy
    /// tick. In real time the policy thread may see a tick's observation more than once or
    /// miss one; a policy that must see every tick exactly once (the `remote` backend, whose
    /// server builds its own history from what it is sent) tells them apart by this.
    pub tick: u64,
}

/// A policy backend.
pub trait Policy: Send {
    /// Reseeds the policy's random source (diffusion sampling noise), for reproducible trials.
    fn reset(&mut self, seed: u64);
    /// Computes one action from 36 inputs (current observation, then the one 6 ticks back).
    /// May take longer than a tick; the executor runs it on its own thread or in virtual time.
    fn act(&mut self, input: &PolicyInput) -> Result<PolicyOutput, PluginError>;
    /// One action from the 36 inputs and what the executor knows beside them (the policy's
    /// clock, the TCP pose in the nominal hole frame). The executor calls this one. A policy
    /// that takes only the paper's inputs (its models, the default) ignores the context; a
    /// model trained with `tacdiff train --clock` or `--pose` needs it.
    fn act_at(&mut self, input: &PolicyInput, context: &PolicyContext) -> Result<PolicyOutput, PluginError> {
        let _ = context;
        self.act(input)
    }
    /// Whether the policy can only run beside a real robot, in real time (a link to another
    /// computer, whose time does not stop with the simulator's). The executor refuses to run
    /// such a policy with a simulated driver.
    fn needs_real_time(&self) -> bool {
        false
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
