//! The reference f32 forward pass and sampler: straightforward, one layer after another, no
//! caching. Every faster backend is checked against it.

use crate::{Model, ModelError, Schedule};

/// Exact GELU, `x/2 (1 + erf(x / sqrt 2))`, as `torch.nn.GELU()` computes it.
pub fn gelu(x: f32) -> f32 {
    x * 0.5 * (1.0 + libm::erff(x * std::f32::consts::FRAC_1_SQRT_2))
}

fn leaky(x: f32, slope: f32) -> f32 {
    if x > 0.0 { x } else { x * slope }
}

impl Model {
    /// Checks a network input: width and finiteness.
    pub fn check_input(&self, obs: &[f32]) -> Result<(), ModelError> {
        let w = self.config.input_width();
        if obs.len() != w {
            return Err(ModelError::Input(format!(
                "observation has {} values, the model takes {w}",
                obs.len()
            )));
        }
        if let Some(i) = obs.iter().position(|v| !v.is_finite()) {
            return Err(ModelError::Input(format!("observation value {i} is {} (not finite)", obs[i])));
        }
        Ok(())
    }

    /// The observation embedding of one 18-value observation, including the released code's
    /// factor -1.
    pub fn embed_observation(&self, o: &[f32]) -> Vec<f32> {
        let slope = self.config.leaky_slope as f32;
        let mut h = vec![0.0; self.obs1.out];
        self.obs1.apply(o, &mut h);
        for v in &mut h {
            *v = leaky(*v, slope);
        }
        let mut e = vec![0.0; self.obs2.out];
        self.obs2.apply(&h, &mut e);
        for v in &mut e {
            *v = -*v;
        }
        e
    }

    /// The time embedding of t = i / T.
    pub fn embed_time(&self, t: f32) -> Vec<f32> {
        let h: Vec<f32> = self.time1.weight.iter().map(|w| (w * t).sin()).collect();
        let mut e = vec![0.0; self.time2.out];
        self.time2.apply(&h, &mut e);
        e
    }

    /// The action embedding of y.
    pub fn embed_action(&self, y: &[f32]) -> Vec<f32> {
        let slope = self.config.leaky_slope as f32;
        let mut h = vec![0.0; self.act1.out];
        self.act1.apply(y, &mut h);
        for v in &mut h {
            *v = leaky(*v, slope);
        }
        let mut e = vec![0.0; self.act2.out];
        self.act2.apply(&h, &mut e);
        e
    }

    fn block(&self, k: usize, input: &[f32]) -> Vec<f32> {
        let (lin, bn) = (&self.fc[k], &self.bn[k]);
        let eps = self.config.bn_eps as f32;
        let mut h = vec![0.0; lin.out];
        lin.apply(input, &mut h);
        for (r, v) in h.iter_mut().enumerate() {
            let z = (*v - bn.running_mean[r]) / (bn.running_var[r] + eps).sqrt() * bn.weight[r] + bn.bias[r];
            *v = gelu(z);
        }
        h
    }

    /// One call of the noise estimator on an already normalised input: predicted noise for
    /// action `y` at time `t` (= i / T). `obs` is the 36-value input.
    pub fn forward(&self, obs: &[f32], y: &[f32], t: f32) -> Vec<f32> {
        let od = self.config.obs_dim;
        let div = self.config.residual_div as f32;
        let xe = self.embed_observation(&obs[..od]);
        let xpe = self.embed_observation(&obs[od..2 * od]);
        let ye = self.embed_action(y);
        let te = self.embed_time(t);
        let cat1: Vec<f32> = xe.iter().chain(&xpe).chain(&ye).chain(&te).copied().collect();
        let h1 = self.block(0, &cat1);
        let skip = |h: &[f32]| -> Vec<f32> {
            h.iter().map(|v| v / div).chain(y.iter().copied()).chain([t]).collect()
        };
        let in2 = skip(&h1);
        let h2: Vec<f32> = self.block(1, &in2).iter().zip(&in2).map(|(a, r)| a + r).collect();
        let in3 = skip(&h2);
        let h3: Vec<f32> = self.block(2, &in3).iter().zip(&in3).map(|(a, r)| a + r).collect();
        let in4: Vec<f32> = h3.iter().copied().chain(y.iter().copied()).chain([t]).collect();
        let mut eps = vec![0.0; self.fc4.out];
        self.fc4.apply(&in4, &mut eps);
        eps
    }

    /// The full sampler: T steps from i = T down to 1, then `extra_steps` more at i = 1 with
    /// z = 0, from the given noise (layout in [`crate::noise`]). Returns the action in raw
    /// units; when `trace` is given, it receives a_tau after every call (T + extra entries).
    pub fn sample(
        &self,
        schedule: &Schedule,
        obs: &[f32],
        noise: &[f32],
        mut trace: Option<&mut Vec<Vec<f32>>>,
    ) -> Result<Vec<f32>, ModelError> {
        self.check_input(obs)?;
        let a = self.config.action_dim;
        if noise.len() != self.config.noise_len() {
            return Err(ModelError::Input(format!(
                "noise has {} values, the sampler needs {}",
                noise.len(),
                self.config.noise_len()
            )));
        }
        let x = self.norm.as_ref().map_or_else(|| obs.to_vec(), |n| n.input(obs));
        let denorm = |y: &[f32]| self.norm.as_ref().map_or_else(|| y.to_vec(), |n| n.action(y));
        let mut y = noise[..a].to_vec();
        for c in 0..schedule.calls() {
            let k = schedule.coefficients(schedule.index_of_call(c));
            let eps = self.forward(&x, &y, k.t);
            let z = schedule.noise_offset(c, a).map(|o| &noise[o..o + a]);
            for j in 0..a {
                let zj = z.map_or(0.0, |z| z[j]);
                y[j] = k.a * (y[j] - eps[j] * k.b) + k.s * zj;
            }
            if let Some(tr) = trace.as_deref_mut() {
                tr.push(denorm(&y));
            }
        }
        Ok(denorm(&y))
    }
}
