//! The `torch` policy backend: the sampler run through libtorch, on the CPU.

use crate::TorchError;
use crate::convert::load_into;
use crate::net::{TorchNet, matrix};
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use tacdiff_core::observation::PolicyInput;
use tacdiff_core::params::{ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::policy::{Policy, PolicyFactory, PolicyOutput};
use tacdiff_diffusion_model::noise::{fill_standard_normal, noise_rng};
use tacdiff_diffusion_model::{Model, Normalisation, Schedule, StepCoefficients};
use tch::nn::VarStore;
use tch::{Device, Tensor};

/// One loaded model, sampling actions with libtorch.
pub struct TorchPolicy {
    // Owns the variables the net's modules refer to.
    _vs: VarStore,
    net: TorchNet,
    calls: Vec<StepCoefficients>,
    noise_offsets: Vec<Option<usize>>,
    norm: Option<Normalisation>,
    action_dim: usize,
    input_width: usize,
    noise_len: usize,
    rng: ChaCha8Rng,
    noise: Vec<f32>,
}

impl TorchPolicy {
    /// Loads a safetensors model (config JSON beside it, or in its metadata).
    pub fn load(path: &Path, seed: u64, threads: usize) -> Result<Self, TorchError> {
        let m = Model::load(path)?;
        Self::from_model(&m, seed, threads)
    }

    /// Builds the policy from weights in memory. `threads` sets libtorch's intra-op threads
    /// (a process-wide setting in libtorch).
    pub fn from_model(m: &Model, seed: u64, threads: usize) -> Result<Self, TorchError> {
        let c = &m.config;
        if c.input_width() != 36 || c.action_dim != 6 {
            return Err(TorchError::Unsupported(format!(
                "input width {}, action width {}; the policy needs 36 -> 6",
                c.input_width(),
                c.action_dim
            )));
        }
        if !(1..=64).contains(&threads) {
            return Err(TorchError::Option(format!("threads = {threads} (1..=64)")));
        }
        tch::set_num_threads(threads as i32);
        let vs = VarStore::new(Device::Cpu);
        let net = TorchNet::new(&vs.root(), c);
        load_into(&vs, m)?;
        let s = Schedule::new(c);
        Ok(Self {
            calls: s.calls_coefficients(),
            noise_offsets: (0..s.calls()).map(|k| s.noise_offset(k, c.action_dim)).collect(),
            _vs: vs,
            net,
            norm: m.norm.clone(),
            action_dim: c.action_dim,
            input_width: c.input_width(),
            noise_len: c.noise_len(),
            rng: noise_rng(seed),
            noise: vec![0.0; c.noise_len()],
        })
    }

    /// Values of noise one action consumes.
    pub fn noise_len(&self) -> usize {
        self.noise_len
    }

    /// Restarts the noise stream.
    pub fn reseed(&mut self, seed: u64) {
        self.rng = noise_rng(seed);
    }

    /// One action from the seeded noise stream.
    pub fn act_slice(&mut self, obs: &[f32]) -> Result<Vec<f32>, TorchError> {
        let mut noise = std::mem::take(&mut self.noise);
        fill_standard_normal(&mut self.rng, &mut noise);
        let r = self.act_with_noise(obs, &noise, None);
        self.noise = noise;
        r
    }

    /// One action from the given noise (layout of `tacdiff_diffusion_model::noise`); `trace`
    /// receives a_tau after every network call.
    pub fn act_with_noise(
        &self,
        obs: &[f32],
        noise: &[f32],
        mut trace: Option<&mut Vec<Vec<f32>>>,
    ) -> Result<Vec<f32>, TorchError> {
        if obs.len() != self.input_width {
            return Err(TorchError::Input(format!(
                "observation has {} values, the model takes {}",
                obs.len(),
                self.input_width
            )));
        }
        if let Some(i) = obs.iter().position(|v| !v.is_finite()) {
            return Err(TorchError::Input(format!("observation value {i} is {} (not finite)", obs[i])));
        }
        if noise.len() != self.noise_len {
            return Err(TorchError::Input(format!(
                "noise has {} values, the sampler needs {}",
                noise.len(),
                self.noise_len
            )));
        }
        let a = self.action_dim;
        let x = self.norm.as_ref().map_or_else(|| obs.to_vec(), |n| n.input(obs));
        let denorm = |y: Vec<f32>| match &self.norm {
            Some(n) => n.action(&y),
            None => y,
        };
        let x = matrix(&x, self.input_width);
        let y = tch::no_grad(|| -> Result<Vec<f32>, TorchError> {
            let mut y = matrix(&noise[..a], a);
            for (k, c) in self.calls.iter().enumerate() {
                let t = Tensor::from_slice(&[c.t]).reshape([1, 1]);
                let eps = self.net.forward(&x, &y, &t, false);
                // Same arithmetic, in the same f32 order, as the reference sampler.
                y = (&y - eps * f64::from(c.b)) * f64::from(c.a);
                if let Some(o) = self.noise_offsets[k] {
                    y += matrix(&noise[o..o + a], a) * f64::from(c.s);
                }
                if let Some(tr) = trace.as_deref_mut() {
                    tr.push(denorm(to_vec(&y)?));
                }
            }
            to_vec(&y)
        })?;
        let y = denorm(y);
        if y.iter().any(|v| !v.is_finite()) {
            return Err(TorchError::NonFinite(y));
        }
        Ok(y)
    }
}

fn to_vec(t: &Tensor) -> Result<Vec<f32>, TorchError> {
    Vec::<f32>::try_from(&t.flatten(0, -1)).map_err(|e| TorchError::Torch(e.to_string()))
}

impl Policy for TorchPolicy {
    fn reset(&mut self, seed: u64) {
        self.reseed(seed);
    }

    fn act(&mut self, input: &PolicyInput) -> Result<PolicyOutput, PluginError> {
        let y = self.act_slice(input)?;
        let mut out = [0.0f32; 6];
        if y.len() != out.len() {
            return Err(PluginError::failed(format!("model action width {} is not 6", y.len())));
        }
        out.copy_from_slice(&y);
        Ok(out)
    }
}

/// Builds `torch` policies.
pub struct TorchFactory;

const PARAMS: &[ParamSpec] = &[
    ParamSpec::path(
        "model",
        None,
        "Weights: a safetensors file; its config is the JSON file of the same name beside it (df3.safetensors -> df3.json), else the file's metadata.",
    ),
    ParamSpec::integer(
        "seed",
        0,
        0.0,
        9.007_199_254_740_992e15,
        "Seed of the sampling noise (ChaCha8, Box-Muller).",
    ),
    ParamSpec::integer("threads", 1, 1.0, 64.0, "libtorch intra-op threads (process-wide)."),
];

impl PolicyFactory for TorchFactory {
    fn name(&self) -> &str {
        "torch"
    }

    fn description(&self) -> &str {
        "TacDiffusion sampler through libtorch 2.15 (tch), CPU"
    }

    fn params(&self) -> &[ParamSpec] {
        PARAMS
    }

    fn create(&self, params: &Params) -> Result<Box<dyn Policy>, PluginError> {
        let path = params.text("model");
        if path.is_empty() {
            return Err(TorchError::Option("`model` (a safetensors path) is required".into()).into());
        }
        let seed = params.integer("seed");
        let seed =
            u64::try_from(seed).map_err(|_| TorchError::Option(format!("seed = {seed} (must be >= 0)")))?;
        let threads = params.integer("threads").max(1) as usize;
        Ok(Box::new(TorchPolicy::load(Path::new(path), seed, threads)?))
    }
}
