//! The `torch` policy backend: the sampler run through libtorch, on the CPU.

use crate::TorchError;
use crate::convert::load_into;
use crate::net::{TorchNet, matrix};
use std::path::Path;
use tacdiff_core::observation::PolicyInput;
use tacdiff_core::params::{Param, ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::policy::{Policy, PolicyFactory, PolicyOutput};
use tacdiff_diffusion_model::backend::{self, NoiseStream, io};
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
    noise: NoiseStream,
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
        io::check_paper_shape(c)?;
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
            noise: NoiseStream::new(seed, c.noise_len()),
        })
    }

    /// Values of noise one action consumes.
    pub fn noise_len(&self) -> usize {
        self.noise_len
    }

    /// Restarts the noise stream.
    pub fn reseed(&mut self, seed: u64) {
        self.noise.reseed(seed);
    }

    /// One action from the seeded noise stream.
    pub fn act_slice(&mut self, obs: &[f32]) -> Result<Vec<f32>, TorchError> {
        let mut noise = std::mem::take(&mut self.noise);
        let r = self.act_with_noise(obs, noise.draw(), None);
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
        io::check_observation(obs, self.input_width)?;
        // Not `self.noise.len()`: `act_slice` lends the stream out while it runs.
        io::check_noise_len(noise, self.noise_len)?;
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
        io::check_finite(&y)?;
        Ok(y)
    }
}

fn to_vec(t: &Tensor) -> Result<Vec<f32>, TorchError> {
    Vec::<f32>::try_from(&t.flatten(0, -1)).map_err(crate::torch)
}

impl Policy for TorchPolicy {
    fn reset(&mut self, seed: u64) {
        self.reseed(seed);
    }

    fn act(&mut self, input: &PolicyInput) -> Result<PolicyOutput, PluginError> {
        let y = self.act_slice(input)?;
        Ok(io::policy_action::<crate::TorchEngineError>(&y)?)
    }
}

/// Builds `torch` policies.
pub struct TorchFactory;

const THREADS: Param<i64> = backend::params::threads(64.0, "libtorch intra-op threads (process-wide).");
const PARAMS: &[ParamSpec] = &[backend::params::MODEL.spec(), backend::params::SEED.spec(), THREADS.spec()];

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
        let path = backend::params::model_path::<crate::TorchEngineError>(
            params,
            backend::params::MODEL,
            "a safetensors path",
        )?;
        let seed = backend::params::seed::<crate::TorchEngineError>(params)?;
        let threads = backend::params::thread_count::<crate::TorchEngineError>(params, THREADS)?;
        Ok(Box::new(TorchPolicy::load(path, seed, threads)?))
    }
}
