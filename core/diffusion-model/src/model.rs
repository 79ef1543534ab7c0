//! The weights of one model, typed by layer, with construction, validation and random init.

use crate::layout::{linear_names, names, tensor_specs};
use crate::{ModelConfig, ModelError};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use std::collections::BTreeMap;

/// One `torch.nn.Linear`: `y = W x + b`, W row-major `[out, inp]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Linear {
    /// Output width.
    pub out: usize,
    /// Input width.
    pub inp: usize,
    /// Row-major `[out, inp]`.
    pub weight: Vec<f32>,
    /// `[out]`; zeros where the layer has no bias.
    pub bias: Vec<f32>,
    /// Whether the layer has a bias tensor in the file.
    pub has_bias: bool,
}

impl Linear {
    /// Zero layer.
    pub fn zeros(out: usize, inp: usize, has_bias: bool) -> Self {
        Self { out, inp, weight: vec![0.0; out * inp], bias: vec![0.0; out], has_bias }
    }

    /// Row `r` of the weight.
    pub fn row(&self, r: usize) -> &[f32] {
        &self.weight[r * self.inp..(r + 1) * self.inp]
    }

    /// `y = W x + b` in f32, accumulating in input order (the reference).
    pub fn apply(&self, x: &[f32], y: &mut [f32]) {
        for (r, yr) in y.iter_mut().enumerate().take(self.out) {
            let mut acc = 0.0f32;
            for (w, v) in self.row(r).iter().zip(x) {
                acc += w * v;
            }
            *yr = acc + self.bias[r];
        }
    }
}

/// One `torch.nn.BatchNorm1d` in eval mode.
#[derive(Clone, Debug, PartialEq)]
pub struct BatchNorm {
    /// gamma.
    pub weight: Vec<f32>,
    /// beta.
    pub bias: Vec<f32>,
    /// Running mean.
    pub running_mean: Vec<f32>,
    /// Running variance.
    pub running_var: Vec<f32>,
}

impl BatchNorm {
    /// Identity statistics.
    pub fn identity(n: usize) -> Self {
        Self {
            weight: vec![1.0; n],
            bias: vec![0.0; n],
            running_mean: vec![0.0; n],
            running_var: vec![1.0; n],
        }
    }
}

/// Normalisation statistics (`normalise: true` only; the released code has none).
#[derive(Clone, Debug, PartialEq)]
pub struct Normalisation {
    /// Mean of the 36 inputs.
    pub obs_mean: Vec<f32>,
    /// Standard deviation of the 36 inputs.
    pub obs_std: Vec<f32>,
    /// Mean of the action.
    pub action_mean: Vec<f32>,
    /// Standard deviation of the action.
    pub action_std: Vec<f32>,
}

impl Normalisation {
    /// The network input of raw inputs: (x - mean) / std.
    pub fn input(&self, obs: &[f32]) -> Vec<f32> {
        obs.iter().zip(&self.obs_mean).zip(&self.obs_std).map(|((v, m), s)| (v - m) / s).collect()
    }

    /// The raw action of a network output: y std + mean.
    pub fn action(&self, y: &[f32]) -> Vec<f32> {
        y.iter().zip(&self.action_mean).zip(&self.action_std).map(|((v, m), s)| v * s + m).collect()
    }
}

/// A complete noise estimator: config plus every weight.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// Architecture and sampler settings.
    pub config: ModelConfig,
    /// Observation embedding, Linear(18, E) (shared by current and previous observation).
    pub obs1: Linear,
    /// Observation embedding, Linear(E, E) after LeakyReLU.
    pub obs2: Linear,
    /// Action embedding, Linear(A, E).
    pub act1: Linear,
    /// Action embedding, Linear(E, E) after LeakyReLU.
    pub act2: Linear,
    /// Time embedding, Linear(1, E) without bias, then sin.
    pub time1: Linear,
    /// Time embedding, Linear(E, E).
    pub time2: Linear,
    /// fc1 (4E -> N), fc2 and fc3 (N + A + 1 -> N).
    pub fc: [Linear; 3],
    /// BatchNorm of fc1..fc3.
    pub bn: [BatchNorm; 3],
    /// fc4 (N + A + 1 -> A).
    pub fc4: Linear,
    /// Normalisation statistics, when the config asks for them.
    pub norm: Option<Normalisation>,
}

impl Model {
    /// A model of all-zero weights (identity BatchNorm) for `config`.
    pub fn zeros(config: &ModelConfig) -> Result<Self, ModelError> {
        config.validate()?;
        let c = config;
        let (e, n, a) = (c.embed, c.hidden, c.action_dim);
        let norm = c.normalise.then(|| Normalisation {
            obs_mean: vec![0.0; c.input_width()],
            obs_std: vec![1.0; c.input_width()],
            action_mean: vec![0.0; a],
            action_std: vec![1.0; a],
        });
        Ok(Self {
            config: c.clone(),
            obs1: Linear::zeros(e, c.obs_dim, true),
            obs2: Linear::zeros(e, e, true),
            act1: Linear::zeros(e, a, true),
            act2: Linear::zeros(e, e, true),
            time1: Linear::zeros(e, 1, false),
            time2: Linear::zeros(e, e, true),
            fc: [
                Linear::zeros(n, 4 * e, true),
                Linear::zeros(n, c.skip_width(), true),
                Linear::zeros(n, c.skip_width(), true),
            ],
            bn: [BatchNorm::identity(n), BatchNorm::identity(n), BatchNorm::identity(n)],
            fc4: Linear::zeros(a, c.skip_width(), true),
            norm,
        })
    }

    /// Random weights as PyTorch initialises a Linear (uniform in +-1/sqrt(fan_in)), with
    /// non-trivial BatchNorm statistics so that tests exercise every term. Deterministic in `seed`.
    pub fn random(config: &ModelConfig, seed: u64) -> Result<Self, ModelError> {
        let mut m = Self::zeros(config)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut uni = move |lo: f32, hi: f32| {
            let u = (rng.next_u32() >> 8) as f32 / (1u32 << 24) as f32;
            lo + (hi - lo) * u
        };
        let init = |l: &mut Linear, uni: &mut dyn FnMut(f32, f32) -> f32| {
            let k = 1.0 / (l.inp as f32).sqrt();
            for w in &mut l.weight {
                *w = uni(-k, k);
            }
            if l.has_bias {
                for b in &mut l.bias {
                    *b = uni(-k, k);
                }
            }
        };
        for l in [&mut m.obs1, &mut m.obs2, &mut m.act1, &mut m.act2, &mut m.time2, &mut m.fc4] {
            init(l, &mut uni);
        }
        for l in &mut m.fc {
            init(l, &mut uni);
        }
        // The time embedding's first layer maps t/T in [0, 1] to sin arguments: give it a range
        // of frequencies like a trained SIREN (PyTorch's default would be +-1).
        for w in &mut m.time1.weight {
            *w = uni(-6.0, 6.0);
        }
        for bn in &mut m.bn {
            for g in &mut bn.weight {
                *g = uni(0.6, 1.4);
            }
            for b in &mut bn.bias {
                *b = uni(-0.2, 0.2);
            }
            for mu in &mut bn.running_mean {
                *mu = uni(-0.3, 0.3);
            }
            for v in &mut bn.running_var {
                *v = uni(0.2, 1.5);
            }
        }
        if let Some(norm) = &mut m.norm {
            for (mu, s) in norm.obs_mean.iter_mut().zip(&mut norm.obs_std) {
                *mu = uni(-1.0, 1.0);
                *s = uni(0.5, 2.0);
            }
            for (mu, s) in norm.action_mean.iter_mut().zip(&mut norm.action_std) {
                *mu = uni(-1.0, 1.0);
                *s = uni(0.5, 2.0);
            }
        }
        Ok(m)
    }

    /// Trainable parameters (excluding BatchNorm running statistics).
    pub fn parameter_count(&self) -> usize {
        self.config.parameter_count()
    }

    /// Every tensor as (name, shape, data), in the order of [`tensor_specs`].
    pub fn tensors(&self) -> Vec<(String, Vec<usize>, &[f32])> {
        let mut out: Vec<(String, Vec<usize>, &[f32])> = Vec::new();
        let layers: [(&str, &Linear); 10] = [
            (names::OBS1, &self.obs1),
            (names::OBS2, &self.obs2),
            (names::ACT1, &self.act1),
            (names::ACT2, &self.act2),
            (names::TIME1, &self.time1),
            (names::TIME2, &self.time2),
            (names::FC_LINEAR[0], &self.fc[0]),
            (names::FC_LINEAR[1], &self.fc[1]),
            (names::FC_LINEAR[2], &self.fc[2]),
            (names::FC4, &self.fc4),
        ];
        for (prefix, l) in layers {
            let (w, b) = linear_names(prefix);
            out.push((w, vec![l.out, l.inp], &l.weight));
            if l.has_bias {
                out.push((b, vec![l.out], &l.bias));
            }
        }
        for (p, bn) in names::FC_NORM.iter().zip(&self.bn) {
            let n = bn.weight.len();
            out.push((format!("{p}.weight"), vec![n], &bn.weight));
            out.push((format!("{p}.bias"), vec![n], &bn.bias));
            out.push((format!("{p}.running_mean"), vec![n], &bn.running_mean));
            out.push((format!("{p}.running_var"), vec![n], &bn.running_var));
        }
        if let Some(norm) = &self.norm {
            let parts: [&Vec<f32>; 4] = [&norm.obs_mean, &norm.obs_std, &norm.action_mean, &norm.action_std];
            for (name, t) in names::NORM.iter().zip(parts) {
                out.push(((*name).to_string(), vec![t.len()], t));
            }
        }
        out
    }

    /// Builds a model from named tensors, checking that every tensor the config needs is
    /// present, has the right shape and is finite. Extra tensors (`num_batches_tracked`) are
    /// ignored.
    pub fn from_tensors(
        config: &ModelConfig,
        tensors: &BTreeMap<String, (Vec<usize>, Vec<f32>)>,
    ) -> Result<Self, ModelError> {
        config.validate()?;
        let specs = tensor_specs(config);
        // Every tensor is checked before the model is allocated, so a config that asks for a huge
        // network (hidden = 65536: 17 GB) is refused by the file's own tensors, not by an OOM.
        for spec in &specs {
            let (shape, data) =
                tensors.get(&spec.name).ok_or_else(|| ModelError::MissingWeight(spec.name.clone()))?;
            // A [out] bias may be stored as [out]; a [out, 1] matrix as [out, 1]. Accept only exact.
            if *shape != spec.shape || data.len() != spec.numel() {
                return Err(ModelError::Shape {
                    name: spec.name.clone(),
                    found: shape.clone(),
                    expected: spec.shape.clone(),
                });
            }
        }
        let mut m = Self::zeros(config)?;
        for spec in &specs {
            let (_, data) =
                tensors.get(&spec.name).ok_or_else(|| ModelError::MissingWeight(spec.name.clone()))?;
            if data.iter().any(|v| !v.is_finite()) {
                return Err(ModelError::NonFinite(spec.name.clone()));
            }
            let dst = m.slot_mut(&spec.name).ok_or_else(|| ModelError::MissingWeight(spec.name.clone()))?;
            dst.copy_from_slice(data);
        }
        if let Some(norm) = &m.norm
            && norm.obs_std.iter().chain(&norm.action_std).any(|s| *s <= 0.0)
        {
            return Err(ModelError::Config("normalisation standard deviations must be positive".into()));
        }
        if m.bn.iter().any(|bn| bn.running_var.iter().any(|v| *v < 0.0)) {
            return Err(ModelError::Config("BatchNorm running variance is negative".into()));
        }
        Ok(m)
    }

    fn slot_mut(&mut self, name: &str) -> Option<&mut Vec<f32>> {
        fn lin<'a>(l: &'a mut Linear, field: &str) -> Option<&'a mut Vec<f32>> {
            match field {
                "weight" => Some(&mut l.weight),
                "bias" => Some(&mut l.bias),
                _ => None,
            }
        }
        let (prefix, field) = name.rsplit_once('.')?;
        match prefix {
            names::OBS1 => return lin(&mut self.obs1, field),
            names::OBS2 => return lin(&mut self.obs2, field),
            names::ACT1 => return lin(&mut self.act1, field),
            names::ACT2 => return lin(&mut self.act2, field),
            names::TIME1 => return lin(&mut self.time1, field),
            names::TIME2 => return lin(&mut self.time2, field),
            names::FC4 => return lin(&mut self.fc4, field),
            _ => {}
        }
        if let Some(i) = names::FC_LINEAR.iter().position(|p| *p == prefix) {
            return lin(&mut self.fc[i], field);
        }
        if let Some(i) = names::FC_NORM.iter().position(|p| *p == prefix) {
            let bn = &mut self.bn[i];
            return match field {
                "weight" => Some(&mut bn.weight),
                "bias" => Some(&mut bn.bias),
                "running_mean" => Some(&mut bn.running_mean),
                "running_var" => Some(&mut bn.running_var),
                _ => None,
            };
        }
        let norm = self.norm.as_mut()?;
        match name {
            "norm.obs_mean" => Some(&mut norm.obs_mean),
            "norm.obs_std" => Some(&mut norm.obs_std),
            "norm.action_mean" => Some(&mut norm.action_mean),
            "norm.action_std" => Some(&mut norm.action_std),
            _ => None,
        }
    }
}
