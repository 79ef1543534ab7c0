//! The DDPM noise schedule of the released code.
//!
//! Arrays have T + 1 entries indexed 0..=T. `beta[i] = b1 + (b2 - b1) (i - 1) / (T - 1)` for
//! i >= 1, so `beta[1] = b1` and `beta[T] = b2`; `beta[0]` is set to b1 as well.
//! `alpha = 1 - beta` and `alpha_bar[i] = prod_{k=0..=i} alpha[k]`: the product includes
//! index 0, so even `alpha_bar[1] = (1 - b1)^2`.
//!
//! Checked against the constants baked into the authors' released ONNX graphs (the
//! `onnx` feature's tests): 1/sqrt(alpha_i) of the first step is 1/sqrt(1 - b2) there, and
//! every coefficient agrees to 6e-5 relative (the worst, (1 - alpha_1) / sqrt(1 - alpha_bar_1),
//! suffers f32 cancellation on the authors' side; this schedule is computed in f64).

use crate::ModelConfig;

/// Schedule coefficients, computed in f64 (the sampler uses them as f32).
#[derive(Clone, Debug, PartialEq)]
pub struct Schedule {
    /// T.
    pub steps: usize,
    /// Extra calls at i = 1.
    pub extra_steps: usize,
    /// beta[0..=T].
    pub beta: Vec<f64>,
    /// alpha = 1 - beta.
    pub alpha: Vec<f64>,
    /// Cumulative product of alpha including index 0.
    pub alpha_bar: Vec<f64>,
}

/// The coefficients of one sampler call: `y <- a (y - b eps) + s z`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepCoefficients {
    /// Schedule index i (T down to 1; stays 1 for the extra calls).
    pub index: usize,
    /// The network's time input t = i / T.
    pub t: f32,
    /// 1 / sqrt(alpha_i).
    pub a: f32,
    /// (1 - alpha_i) / sqrt(1 - alpha_bar_i).
    pub b: f32,
    /// sqrt(beta_i) when i > 1 (a fresh z is drawn), else 0 (z = 0).
    pub s: f32,
}

impl Schedule {
    /// The schedule of `config`.
    pub fn new(config: &ModelConfig) -> Self {
        let t = config.steps;
        let (b1, b2) = (config.beta1, config.beta2);
        let span = (t.max(2) - 1) as f64;
        let mut beta: Vec<f64> = (0..t + 1).map(|i| b1 + (b2 - b1) * (i as f64 - 1.0) / span).collect();
        beta[0] = b1;
        let alpha: Vec<f64> = beta.iter().map(|b| 1.0 - b).collect();
        let mut alpha_bar = Vec::with_capacity(alpha.len());
        let mut acc = 0.0f64;
        for a in &alpha {
            // exp(cumsum(log alpha)), as the released code computes it.
            acc += a.ln();
            alpha_bar.push(acc.exp());
        }
        Self { steps: t, extra_steps: config.extra_steps, beta, alpha, alpha_bar }
    }

    /// Number of network calls per action.
    pub fn calls(&self) -> usize {
        self.steps + self.extra_steps
    }

    /// Schedule index of call `c` (0-based): T, T-1, ..., 1, then 1 for every extra call.
    pub fn index_of_call(&self, c: usize) -> usize {
        self.steps.saturating_sub(c).max(1)
    }

    /// Coefficients of schedule index `i` (1..=T).
    pub fn coefficients(&self, i: usize) -> StepCoefficients {
        let a = 1.0 / self.alpha[i].sqrt();
        let b = (1.0 - self.alpha[i]) / (1.0 - self.alpha_bar[i]).sqrt();
        let s = if i > 1 { self.beta[i].sqrt() } else { 0.0 };
        StepCoefficients {
            index: i,
            t: (i as f64 / self.steps as f64) as f32,
            a: a as f32,
            b: b as f32,
            s: s as f32,
        }
    }

    /// Coefficients of every call, in order.
    pub fn calls_coefficients(&self) -> Vec<StepCoefficients> {
        (0..self.calls()).map(|c| self.coefficients(self.index_of_call(c))).collect()
    }

    /// Offset into the noise buffer of the z of call `c`, or None when that call uses z = 0.
    /// The buffer holds the initial y (`action_dim` values) then one z per call with i > 1.
    pub fn noise_offset(&self, c: usize, action_dim: usize) -> Option<usize> {
        (self.index_of_call(c) > 1).then_some((c + 1) * action_dim)
    }
}
