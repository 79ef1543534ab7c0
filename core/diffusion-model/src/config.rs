//! The architecture and sampler configuration, stored as JSON beside the weights.
//!
//! Where the paper and the released code differ, the value is configurable and defaults to the
//! released code: `beta2` 0.02 (the paper's table says 0.01), `extra_steps` 8 (the paper does not
//! mention them), `normalise` false (the released code feeds raw SI units).

use crate::ModelError;
use serde::{Deserialize, Serialize};
use tacdiff_core::policy::PolicyContext;

/// Widest fc1..fc3 accepted: the paper's sizes are N = 128..1024; 4096 leaves room to explore
/// while keeping a model under 150 MB (a config is checked before anything is allocated).
pub const MAX_HIDDEN: usize = 4096;

/// Widest embedding accepted (the released one is 128).
pub const MAX_EMBED: usize = 4096;

/// Configuration of the noise estimator and its DDPM sampler.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelConfig {
    /// Width N of fc1..fc3 (128, 256, 512, 1024 give DF1..DF4).
    pub hidden: usize,
    /// Width of the observation, action and time embeddings (128).
    pub embed: usize,
    /// Values per observation (18).
    pub obs_dim: usize,
    /// Observations per input (2: current, then 6 ticks back). The network supports only 2.
    pub n_obs: usize,
    /// Action width (6: the feed-forward wrench).
    pub action_dim: usize,
    /// Diffusion steps T (50).
    pub steps: usize,
    /// First beta of the linear schedule (1e-4).
    pub beta1: f64,
    /// Last beta of the linear schedule (0.02 in the released code; the paper's table says 0.01).
    pub beta2: f64,
    /// Extra denoising calls at t = 1 with z = 0 after the T steps (8 in the released export).
    pub extra_steps: usize,
    /// Whether inputs and outputs are normalised (false in the released code: raw SI units).
    /// When true the file must hold `norm.obs_mean`, `norm.obs_std`, `norm.action_mean` and
    /// `norm.action_std`.
    pub normalise: bool,
    /// BatchNorm epsilon (1e-5).
    pub bn_eps: f64,
    /// Negative slope of the embeddings' LeakyReLU (0.01).
    pub leaky_slope: f64,
    /// Divisor of the residual branches of fc2 and fc3 (1.414, not sqrt 2).
    pub residual_div: f64,
    /// Whether each observation carries the policy's clock as a 19th value (not in the paper;
    /// `tacdiff train --clock`): the seconds since the hand-over to the policy primitive, and for
    /// the previous observation that time minus [`CLOCK_LAG_S`]. It comes last in each
    /// observation.
    pub clock: bool,
    /// Where the clock input stops counting [s] (`tacdiff train --clock-max`): the network sees
    /// min(clock, clock_max_s), in training and in use, so that trials that last longer than
    /// the demonstrations' timed part do not feed it clocks it never saw. `None`: no limit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clock_max_s: Option<f64>,
    /// Hat features of the clock (`tacdiff train --clock-knots K`; 0: none): K more values per
    /// observation, after the clock, the weights with which the clamped clock interpolates
    /// between K knots spread evenly over [0, clock_max_s]. The knot k's value is
    /// max(0, 1 - |t - k h| / h), h = clock_max_s / (K - 1): at most two are non-zero and
    /// they sum to 1. A network fed the clock as one value blurs the expert's sharp timed steps
    /// (a smooth function of one input); over the knots its first layer is any piecewise-linear
    /// function of time with breaks h apart.
    #[serde(skip_serializing_if = "is_zero")]
    pub clock_knots: usize,
    /// Whether each observation carries the TCP pose in the nominal hole frame (not in the
    /// paper; `tacdiff train --pose`): position [m] and rotation vector [rad], after the paper's
    /// values and before the clock.
    pub pose: bool,
    /// Whether each observation keeps the internal wrench f_in, tau_in (true: the paper's).
    /// False (`tacdiff train --no-internal-wrench`) drops those 6 values: in simulation they
    /// are the previous tick's whole command, so a model of the feed-forward can copy its own
    /// last output from them (a loop gain near 1 in closed loop).
    pub internal_wrench: bool,
}

/// Where the internal wrench lies in the paper's observation (f_in xyz, tau_in xyz).
const INTERNAL: std::ops::Range<usize> = 6..12;

/// Values of one observation of the paper (f_ext, tau_ext, f_in, tau_in, v, omega).
pub const PAPER_OBS_DIM: usize = 18;

/// How much older the previous observation is than the current one: 6 ticks at 1 kHz [s] (the
/// released buffer's -1 and -7).
pub const CLOCK_LAG_S: f64 = 0.006;

/// Most clock knots a model may take (a 306-value input at most).
pub const MAX_CLOCK_KNOTS: usize = 128;

/// Widest network input the layout functions write (two observations of every value).
pub const MAX_INPUT_WIDTH: usize = 2 * (PAPER_OBS_DIM + 6 + 1 + MAX_CLOCK_KNOTS);

fn is_zero(n: &usize) -> bool {
    *n == 0
}

impl Default for ModelConfig {
    fn default() -> Self {
        Self::with_hidden(512)
    }
}

impl ModelConfig {
    /// The released defaults with width `hidden`.
    pub fn with_hidden(hidden: usize) -> Self {
        Self {
            hidden,
            embed: 128,
            obs_dim: 18,
            n_obs: 2,
            action_dim: 6,
            steps: 50,
            beta1: 1e-4,
            beta2: 0.02,
            extra_steps: 8,
            normalise: false,
            bn_eps: 1e-5,
            leaky_slope: 0.01,
            residual_div: 1.414,
            clock: false,
            clock_max_s: None,
            clock_knots: 0,
            pose: false,
            internal_wrench: true,
        }
    }

    /// Whether the model takes anything but the paper's 36 inputs (the clock, the pose), or
    /// drops part of them: its input is built by [`Self::network_input`].
    pub fn has_extra_inputs(&self) -> bool {
        self.clock || self.pose || !self.internal_wrench
    }

    /// The input layout in words: the paper's inputs, or the clock, pose and internal-wrench
    /// choices.
    pub fn inputs_in_words(&self) -> String {
        if self.has_extra_inputs() {
            let knots =
                if self.clock_knots > 0 { format!(" ({} knots)", self.clock_knots) } else { String::new() };
            format!(
                "clock {}{knots}, pose {}, internal wrench {}",
                self.clock, self.pose, self.internal_wrench
            )
        } else {
            "the paper's inputs".to_string()
        }
    }

    /// Values of one observation in this layout: the paper's 18, less the internal wrench's 6
    /// when it is dropped, plus 6 with the pose, 1 with the clock and one per clock knot.
    pub fn layout_obs_dim(&self) -> usize {
        PAPER_OBS_DIM - if self.internal_wrench { 0 } else { INTERNAL.len() }
            + if self.pose { 6 } else { 0 }
            + usize::from(self.clock)
            + self.clock_knots
    }

    /// Writes one observation's values in this layout into `out` (at least
    /// [`Self::layout_obs_dim`] long) and returns how many: the paper's values in their order
    /// (without f_in, tau_in unless `internal_wrench`), the pose, the clock [s], its knots.
    pub fn write_observation(&self, obs: &[f32], pose: &[f32; 6], clock_s: f32, out: &mut [f32]) -> usize {
        let mut n = 0;
        for (i, v) in obs.iter().take(PAPER_OBS_DIM).enumerate() {
            if self.internal_wrench || !INTERNAL.contains(&i) {
                out[n] = *v;
                n += 1;
            }
        }
        if self.pose {
            out[n..n + 6].copy_from_slice(pose);
            n += 6;
        }
        if self.clock {
            let t = self.clock_max_s.map_or(clock_s, |m| clock_s.min(m as f32));
            out[n] = t;
            n += 1;
            if let Some(m) = self.clock_max_s.filter(|_| self.clock_knots > 1) {
                let h = (m / (self.clock_knots - 1) as f64) as f32;
                for (k, v) in out[n..n + self.clock_knots].iter_mut().enumerate() {
                    *v = (1.0 - (t - k as f32 * h).abs() / h).max(0.0);
                }
                n += self.clock_knots;
            }
        }
        n
    }

    /// The network input from the policy's 36 inputs (o_curr then o_prev) and its context:
    /// o_curr, then o_prev, each in this layout (the previous observation's clock is
    /// [`CLOCK_LAG_S`] earlier). Writes [`Self::input_width`] values into `out` (at least that
    /// long) and returns how many.
    pub fn network_input(
        &self,
        input: &[f32; 2 * PAPER_OBS_DIM],
        context: &PolicyContext,
        out: &mut [f32],
    ) -> usize {
        let n = self.write_observation(&input[..PAPER_OBS_DIM], &context.pose, context.clock_s as f32, out);
        n + self.write_observation(
            &input[PAPER_OBS_DIM..],
            &context.pose_prev,
            (context.clock_s - CLOCK_LAG_S) as f32,
            &mut out[n..],
        )
    }

    /// DF1..DF4 by index 1..4 (N = 128 * 2^(k-1)).
    pub fn df(k: u32) -> Result<Self, ModelError> {
        match k {
            1..=4 => Ok(Self::with_hidden(128 << (k - 1))),
            _ => Err(ModelError::Config(format!("DF{k} does not exist (DF1..DF4)"))),
        }
    }

    /// Input width: `obs_dim * n_obs` (36).
    pub fn input_width(&self) -> usize {
        self.obs_dim * self.n_obs
    }

    /// Input width of fc2, fc3 and fc4: N + action + 1 (t/T).
    pub fn skip_width(&self) -> usize {
        self.hidden + self.action_dim + 1
    }

    /// Network calls per action: T + extra steps.
    pub fn calls(&self) -> usize {
        self.steps + self.extra_steps
    }

    /// Number of Gaussian values one action consumes: the initial y plus z for every step with
    /// i > 1, i.e. `action_dim * steps`.
    pub fn noise_len(&self) -> usize {
        self.action_dim * self.steps
    }

    /// Checks the values.
    pub fn validate(&self) -> Result<(), ModelError> {
        let bad = |m: String| Err(ModelError::Config(m));
        if self.hidden == 0 || self.hidden > MAX_HIDDEN {
            return bad(format!("hidden = {} (must be 1..={MAX_HIDDEN})", self.hidden));
        }
        if self.embed == 0 || self.embed > MAX_EMBED {
            return bad(format!("embed = {} (must be 1..={MAX_EMBED})", self.embed));
        }
        if self.obs_dim == 0 || self.obs_dim > 1024 || self.action_dim == 0 || self.action_dim > 1024 {
            return bad(format!(
                "obs_dim = {}, action_dim = {} (must be 1..=1024)",
                self.obs_dim, self.action_dim
            ));
        }
        if self.has_extra_inputs() && self.obs_dim != self.layout_obs_dim() {
            return bad(format!(
                "clock = {}, clock_knots = {}, pose = {}, internal_wrench = {} need obs_dim = {}, not {}",
                self.clock,
                self.clock_knots,
                self.pose,
                self.internal_wrench,
                self.layout_obs_dim(),
                self.obs_dim
            ));
        }
        if let Some(m) = self.clock_max_s
            && !(self.clock && m.is_finite() && m > 0.0)
        {
            return bad(format!("clock_max_s = {m} (needs clock = true and a positive number of seconds)"));
        }
        if self.clock_knots > 0
            && !(self.clock_max_s.is_some() && (2..=MAX_CLOCK_KNOTS).contains(&self.clock_knots))
        {
            return bad(format!(
                "clock_knots = {} (needs clock = true, clock_max_s and 2..={MAX_CLOCK_KNOTS} knots)",
                self.clock_knots
            ));
        }
        if self.n_obs != 2 {
            return bad(format!("n_obs = {} (the network takes exactly 2 observations)", self.n_obs));
        }
        if self.steps == 0 || self.steps > 100_000 || self.extra_steps > 100_000 {
            return bad(format!("steps = {}, extra_steps = {}", self.steps, self.extra_steps));
        }
        let ok_beta = |b: f64| b.is_finite() && b > 0.0 && b < 1.0;
        if !ok_beta(self.beta1) || !ok_beta(self.beta2) {
            return bad(format!("beta1 = {}, beta2 = {} (must lie in (0, 1))", self.beta1, self.beta2));
        }
        if !(self.bn_eps.is_finite() && self.bn_eps > 0.0) {
            return bad(format!("bn_eps = {}", self.bn_eps));
        }
        if !(self.leaky_slope.is_finite() && self.residual_div.is_finite() && self.residual_div > 0.0) {
            return bad(format!("leaky_slope = {}, residual_div = {}", self.leaky_slope, self.residual_div));
        }
        Ok(())
    }

    /// Trainable parameters (excluding BatchNorm running statistics).
    /// Equals 2N^2 + 541N + 53040 at the released sizes.
    pub fn parameter_count(&self) -> usize {
        crate::layout::tensor_specs(self).iter().filter(|s| s.trainable).map(|s| s.numel()).sum()
    }

    /// The closed form 2N^2 + 541N + 53040 of the released architecture (embed 128, 18 x 2, 6).
    pub fn released_parameter_formula(n: usize) -> usize {
        2 * n * n + 541 * n + 53040
    }

    /// Parses JSON.
    pub fn from_json(text: &str, origin: &str) -> Result<Self, ModelError> {
        let c: Self = serde_json::from_str(text)
            .map_err(|e| ModelError::ConfigJson { path: origin.to_string(), reason: e.to_string() })?;
        c.validate()?;
        Ok(c)
    }

    /// Renders JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|_| "{}".to_string())
    }
}
