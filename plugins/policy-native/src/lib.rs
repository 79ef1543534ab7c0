//! The `native` policy backend: TacDiffusion's sampler in pure Rust, no runtime library.
//!
//! Same network and noise as the reference in `tacdiff-diffusion-model`, computed faster:
//! the observation embedding and fc1's observation part once per action, the time embedding
//! and every t-dependent bias tabulated per schedule index, BatchNorm and the action
//! embedding's second layer folded into the weights (see `prepared.rs`), f32 or bf16 weights
//! with f32 accumulation in AVX-512 / AVX2 / portable kernels chosen at run time, and
//! optionally the rows of fc1..fc3 split across two threads (see `engine.rs`). A call to
//! [`NativePolicy::act_with_noise`] or [`tacdiff_core::policy::Policy::act`] allocates nothing.
//!
//! Construct with [`NativePolicy::load`] (a safetensors file with its config JSON beside it),
//! [`NativePolicy::from_model`], or through [`NativeFactory`] (backend name `native`, params
//! `model`, `seed`, `threads`, `precision`, `trace`). [`bench::run`] measures actions/s.

pub mod bench;
mod buf;
mod engine;
mod kernels;
mod prepared;

pub use kernels::{Isa, Precision};

use engine::Engine;
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use tacdiff_core::observation::PolicyInput;
use tacdiff_core::params::{ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::policy::{Policy, PolicyContext, PolicyFactory, PolicyOutput};
use tacdiff_diffusion_model::noise::{fill_standard_normal, noise_rng};
use tacdiff_diffusion_model::{MAX_INPUT_WIDTH, Model, ModelConfig, ModelError};
use thiserror::Error;

/// Errors of the native backend.
#[derive(Debug, Error)]
pub enum NativeError {
    /// The model could not be loaded or is unusable.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The model is valid but not a policy of this project (input 36, output 6).
    #[error("model shape unsupported by the policy: {0}")]
    Unsupported(String),
    /// A bad option.
    #[error("invalid option: {0}")]
    Option(String),
    /// Bad runtime input (observation or noise).
    #[error("invalid input: {0}")]
    Input(String),
    /// The sampler produced a non-finite action (weights or inputs far out of range).
    #[error("the sampler produced a non-finite action {0:?}")]
    NonFinite(Vec<f32>),
    /// The worker thread could not be started or died.
    #[error("native backend thread failure: {0}")]
    Thread(String),
}

impl From<NativeError> for PluginError {
    fn from(e: NativeError) -> Self {
        match e {
            NativeError::Option(_) | NativeError::Model(_) | NativeError::Unsupported(_) => {
                PluginError::Params(e.to_string())
            }
            _ => PluginError::from_cause(e),
        }
    }
}

/// How to run the model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NativeOptions {
    /// 1 or 2 threads (the caller's and one worker).
    pub threads: usize,
    /// Weight precision of fc1..fc3.
    pub precision: Precision,
    /// Record a_tau after every denoising call.
    pub trace: bool,
    /// Noise seed.
    pub seed: u64,
    /// Force an instruction set (None: the best available).
    pub isa: Option<Isa>,
}

impl Default for NativeOptions {
    fn default() -> Self {
        Self { threads: 1, precision: Precision::F32, trace: false, seed: 0, isa: None }
    }
}

/// A native TacDiffusion policy.
pub struct NativePolicy {
    engine: Engine,
    rng: ChaCha8Rng,
    noise: Vec<f32>,
    xin: Vec<f32>,
    out: Vec<f32>,
    trace_on: bool,
    trace: Vec<f32>,
    calls: usize,
    action_dim: usize,
    step_bytes: usize,
    /// The model's input layout (`ModelConfig::has_extra_inputs`: clock, pose, no f_in).
    layout: ModelConfig,
}

impl NativePolicy {
    /// Loads `path` (safetensors, config JSON beside it) and prepares it.
    pub fn load(path: &Path, opts: NativeOptions) -> Result<Self, NativeError> {
        let m = Model::load(path)?;
        Self::from_model(&m, opts)
    }

    /// Prepares any model (any input and action width); [`Policy`] additionally needs 36 -> 6.
    pub fn from_model(m: &Model, opts: NativeOptions) -> Result<Self, NativeError> {
        m.config.validate()?;
        if !(1..=2).contains(&opts.threads) {
            return Err(NativeError::Option(format!("threads = {} (1 or 2)", opts.threads)));
        }
        let isa = opts.isa.unwrap_or_else(Isa::detect);
        if !isa.available() {
            return Err(NativeError::Option(format!(
                "instruction set {} is not available on this CPU",
                isa.name()
            )));
        }
        let prep = prepared::Prepared::new(m, opts.precision);
        let step_bytes = prep.step_bytes();
        let calls = prep.calls.len();
        let a = prep.a;
        let noise = vec![0.0; prep.noise_len];
        let engine = Engine::new(prep, isa, opts.threads).map_err(|e| NativeError::Thread(e.to_string()))?;
        Ok(Self {
            engine,
            rng: noise_rng(opts.seed),
            noise,
            xin: vec![0.0; m.config.input_width()],
            out: vec![0.0; a],
            trace_on: opts.trace,
            trace: Vec::with_capacity(calls * a),
            calls,
            action_dim: a,
            step_bytes,
            layout: m.config.clone(),
        })
    }

    /// Reseeds the noise.
    pub fn reseed(&mut self, seed: u64) {
        self.rng = noise_rng(seed);
    }

    /// One action from `obs` with noise drawn from the policy's generator.
    pub fn act_slice(&mut self, obs: &[f32]) -> Result<&[f32], NativeError> {
        fill_standard_normal(&mut self.rng, &mut self.noise);
        self.run(obs, None)
    }

    /// One action from `obs` with the given noise (layout of
    /// `tacdiff_diffusion_model::noise`): the same noise gives the same action as the reference
    /// sampler `Model::sample`, to rounding.
    pub fn act_with_noise(&mut self, obs: &[f32], noise: &[f32]) -> Result<&[f32], NativeError> {
        if noise.len() != self.noise.len() {
            return Err(NativeError::Input(format!(
                "noise has {} values, the sampler needs {}",
                noise.len(),
                self.noise.len()
            )));
        }
        self.run(obs, Some(noise))
    }

    fn run(&mut self, obs: &[f32], external: Option<&[f32]>) -> Result<&[f32], NativeError> {
        let noise: &[f32] = external.unwrap_or(&self.noise);
        if obs.len() != self.xin.len() {
            return Err(NativeError::Input(format!(
                "observation has {} values, the model takes {}",
                obs.len(),
                self.xin.len()
            )));
        }
        if let Some(i) = obs.iter().position(|v| !v.is_finite()) {
            return Err(NativeError::Input(format!("observation value {i} is {} (not finite)", obs[i])));
        }
        if noise.iter().any(|v| !v.is_finite()) {
            return Err(NativeError::Input("noise is not finite".into()));
        }
        match &self.engine.prepared().norm {
            Some([m, s, _, _]) => {
                for (((x, o), m), s) in self.xin.iter_mut().zip(obs).zip(m).zip(s) {
                    *x = (o - m) / s;
                }
            }
            None => self.xin.copy_from_slice(obs),
        }
        self.trace.clear();
        let trace = if self.trace_on { Some(&mut self.trace) } else { None };
        let y = self
            .engine
            .run(&self.xin, noise, trace)
            .map_err(|_| NativeError::Thread("worker thread died".into()))?;
        self.out.copy_from_slice(y);
        if let Some([_, _, m, s]) = &self.engine.prepared().norm {
            for ((v, m), s) in self.out.iter_mut().zip(m).zip(s) {
                *v = *v * s + m;
            }
            let a = self.action_dim;
            for chunk in self.trace.chunks_exact_mut(a) {
                for ((v, m), s) in chunk.iter_mut().zip(m).zip(s) {
                    *v = *v * s + m;
                }
            }
        }
        if self.out.iter().any(|v| !v.is_finite()) {
            return Err(NativeError::NonFinite(self.out.clone()));
        }
        Ok(&self.out)
    }

    /// a_tau after every call of the last action (`calls()` entries of `action_dim` values),
    /// when tracing is on.
    pub fn trace(&self) -> Option<impl Iterator<Item = &[f32]>> {
        self.trace_on.then(|| self.trace.chunks_exact(self.action_dim))
    }

    /// The flat trace (`calls() * action_dim` values), when tracing is on.
    pub fn trace_flat(&self) -> Option<&[f32]> {
        self.trace_on.then_some(&self.trace[..])
    }

    /// Network calls per action.
    pub fn calls(&self) -> usize {
        self.calls
    }

    /// Instruction set in use.
    pub fn isa(&self) -> Isa {
        self.engine.isa()
    }

    /// Threads in use.
    pub fn threads(&self) -> usize {
        self.engine.threads()
    }

    /// Times the two-thread engine fell back to one thread for a while (2000 actions) because
    /// barrier waits outlasted their spin: the second core was busy with other work.
    pub fn fallbacks(&self) -> u64 {
        self.engine.fallbacks()
    }

    /// Weight bytes read per denoising call.
    pub fn step_bytes(&self) -> usize {
        self.step_bytes
    }
}

impl Policy for NativePolicy {
    fn reset(&mut self, seed: u64) {
        self.reseed(seed);
    }

    fn act(&mut self, input: &PolicyInput) -> Result<PolicyOutput, PluginError> {
        if self.layout.has_extra_inputs() {
            return Err(PluginError::failed(
                "the model takes inputs beside the paper's 36 (trained with --clock, --pose or \
                 --no-internal-wrench): call act_at",
            ));
        }
        self.act_inputs(input)
    }

    fn act_at(&mut self, input: &PolicyInput, context: &PolicyContext) -> Result<PolicyOutput, PluginError> {
        if !self.layout.has_extra_inputs() {
            return self.act_inputs(input);
        }
        let mut x = [0.0f32; MAX_INPUT_WIDTH];
        let n = self.layout.network_input(input, context, &mut x);
        self.act_inputs(&x[..n])
    }
}

impl NativePolicy {
    /// One action from the network's whole input (36 values, or 38 with the clock).
    fn act_inputs(&mut self, input: &[f32]) -> Result<PolicyOutput, PluginError> {
        let y = self.act_slice(input)?;
        let mut out = [0.0f32; 6];
        if y.len() != out.len() {
            return Err(PluginError::failed(format!("model action width {} is not 6", y.len())));
        }
        out.copy_from_slice(y);
        Ok(out)
    }
}

/// Builds `native` policies.
pub struct NativeFactory;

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
    ParamSpec::integer(
        "threads",
        1,
        1.0,
        2.0,
        "Threads per action: 1, or 2 (the rows of fc1..fc3 split across two cores; the second thread spins while actions come back to back).",
    ),
    ParamSpec::text(
        "precision",
        Some("f32"),
        "Weights of fc1..fc3: f32 (matches the reference and ONNX Runtime to ~2e-6), f16 or bf16 (half the memory traffic, f32 accumulation; on the released DF3 ~6e-4 and ~2e-3 relative), or int8 (a quarter; per-row scales, 16-bit activations, AVX512-VNNI; ~2e-2 on the released DF3).",
    ),
    ParamSpec::flag("trace", false, "Record a_tau after every denoising call (NativePolicy::trace)."),
];

impl NativeFactory {
    /// Builds a [`NativePolicy`] (the concrete type, for the trace and the benchmark).
    pub fn create_native(&self, params: &Params) -> Result<NativePolicy, NativeError> {
        let path = params.text("model");
        if path.is_empty() {
            return Err(NativeError::Option("`model` (a safetensors path) is required".into()));
        }
        let prec = params.text("precision");
        let precision = if prec.is_empty() {
            Precision::F32
        } else {
            Precision::parse(prec)
                .ok_or_else(|| NativeError::Option(format!("precision `{prec}` (f32, f16, bf16 or int8)")))?
        };
        let threads = match params.integer("threads") {
            0 => 1,
            t @ 1..=2 => t as usize,
            t => return Err(NativeError::Option(format!("threads = {t} (1 or 2)"))),
        };
        let seed = params.integer("seed");
        let seed =
            u64::try_from(seed).map_err(|_| NativeError::Option(format!("seed = {seed} (must be >= 0)")))?;
        let opts = NativeOptions { threads, precision, trace: params.flag("trace"), seed, isa: None };
        let m = Model::load(Path::new(path))?;
        let c = &m.config;
        let fed = c.layout_obs_dim();
        if c.n_obs != 2 || c.obs_dim != fed {
            return Err(NativeError::Unsupported(format!(
                "{path}: input width {} ({} x {}), the policy feeds 36 (18 x 2; other widths only with the clock, pose or internal-wrench flags of model.json)",
                c.input_width(),
                c.obs_dim,
                c.n_obs
            )));
        }
        if c.action_dim != 6 {
            return Err(NativeError::Unsupported(format!(
                "{path}: action width {}, the policy needs 6",
                c.action_dim
            )));
        }
        NativePolicy::from_model(&m, opts)
    }
}

impl PolicyFactory for NativeFactory {
    fn name(&self) -> &str {
        "native"
    }

    fn description(&self) -> &str {
        "TacDiffusion sampler in pure Rust (cached embeddings, folded BatchNorm, f32/bf16 SIMD, 1-2 threads)"
    }

    fn params(&self) -> &[ParamSpec] {
        PARAMS
    }

    fn create(&self, params: &Params) -> Result<Box<dyn Policy>, PluginError> {
        Ok(Box::new(self.create_native(params)?))
    }
}
