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
use std::path::Path;
use tacdiff_core::observation::PolicyInput;
use tacdiff_core::params::{Choice, Param, ParamSpec, Params, concat};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::policy::{Policy, PolicyContext, PolicyFactory, PolicyOutput};
use tacdiff_diffusion_model::backend::{self, BackendError, EngineError, NoiseStream, io};
use tacdiff_diffusion_model::{MAX_INPUT_WIDTH, Model, ModelConfig};
use thiserror::Error;

/// Errors of the native backend: the shared ones, and its engine's.
pub type NativeError = BackendError<NativeEngineError>;

/// What fails in the native engine itself.
#[derive(Debug, Error)]
pub enum NativeEngineError {
    /// The worker thread could not be started.
    #[error("native backend thread failure: cannot start the worker: {0}")]
    Spawn(#[source] std::io::Error),
    /// The worker thread died.
    #[error("native backend thread failure: worker thread died")]
    WorkerDied,
}

impl EngineError for NativeEngineError {}

impl From<NativeEngineError> for NativeError {
    fn from(e: NativeEngineError) -> Self {
        BackendError::Engine(e)
    }
}

impl Choice for Precision {
    const NAMES: &'static [&'static str] = &["f32", "f16", "bf16", "int8"];
    fn from_index(index: usize) -> Option<Self> {
        [Precision::F32, Precision::F16, Precision::Bf16, Precision::Int8].get(index).copied()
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
    /// Scale of the sampling noise (the `noise_scale` parameter; 1: the DDPM sampler as
    /// trained, 0: no noise, every action the deterministic path from y_T = 0).
    pub noise_scale: f32,
}

impl Default for NativeOptions {
    fn default() -> Self {
        Self { threads: 1, precision: Precision::F32, trace: false, seed: 0, isa: None, noise_scale: 1.0 }
    }
}

/// A native TacDiffusion policy.
pub struct NativePolicy {
    engine: Engine,
    noise: NoiseStream,
    noise_scale: f32,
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
        if !(0.0..=1.0).contains(&opts.noise_scale) {
            return Err(NativeError::Option(format!("noise_scale = {} (0..=1)", opts.noise_scale)));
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
        let noise = NoiseStream::new(opts.seed, prep.noise_len);
        let engine = Engine::new(prep, isa, opts.threads).map_err(NativeEngineError::Spawn)?;
        Ok(Self {
            engine,
            noise,
            noise_scale: opts.noise_scale,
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
        self.noise.reseed(seed);
    }

    /// One action from `obs` with noise drawn from the policy's generator (scaled by
    /// [`NativeOptions::noise_scale`]).
    pub fn act_slice(&mut self, obs: &[f32]) -> Result<&[f32], NativeError> {
        self.noise.draw_scaled(self.noise_scale);
        self.run(obs, None)
    }

    /// One action from `obs` with the given noise (layout of
    /// `tacdiff_diffusion_model::noise`): the same noise gives the same action as the reference
    /// sampler `Model::sample`, to rounding.
    pub fn act_with_noise(&mut self, obs: &[f32], noise: &[f32]) -> Result<&[f32], NativeError> {
        io::check_noise_len(noise, self.noise.len())?;
        self.run(obs, Some(noise))
    }

    fn run(&mut self, obs: &[f32], external: Option<&[f32]>) -> Result<&[f32], NativeError> {
        let noise: &[f32] = external.unwrap_or(self.noise.current());
        io::check_observation(obs, self.xin.len())?;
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
        let y = self.engine.run(&self.xin, noise, trace).map_err(|_| NativeEngineError::WorkerDied)?;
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
        io::check_finite(&self.out)?;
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
        Ok(io::policy_action::<NativeEngineError>(y)?)
    }
}

/// Builds `native` policies.
pub struct NativeFactory;

const THREADS: Param<i64> = backend::params::threads(
    2.0,
    "Threads per action: 1, or 2 (the rows of fc1..fc3 split across two cores; the second thread spins while actions come back to back).",
);
const PRECISION: Param<Precision> = Param::choice(
    "precision",
    "f32",
    "Weights of fc1..fc3: f32 (matches the reference and ONNX Runtime to ~2e-6), f16 or bf16 (half the memory traffic, f32 accumulation; on the released DF3 ~6e-4 and ~2e-3 relative), or int8 (a quarter; per-row scales, 16-bit activations, AVX512-VNNI; ~2e-2 on the released DF3).",
);
const TRACE: Param<bool> =
    Param::flag("trace", false, "Record a_tau after every denoising call (NativePolicy::trace).");
const NOISE_SCALE: Param<f64> = Param::scalar(
    "noise_scale",
    "",
    1.0,
    0.0,
    1.0,
    "Scale of the sampling noise (the initial y_T and every step's z): 1 samples the trained distribution, 0 gives the deterministic path from y_T = 0 (the same action for the same input).",
);
const OWN: &[ParamSpec] = &[PRECISION.spec(), TRACE.spec(), NOISE_SCALE.spec()];
const SHARED: &[ParamSpec] = &[backend::params::MODEL.spec(), backend::params::SEED.spec(), THREADS.spec()];
const PARAMS: [ParamSpec; SHARED.len() + OWN.len()] = concat(&[SHARED, OWN]);

impl NativeFactory {
    /// Builds a [`NativePolicy`] (the concrete type, for the trace and the benchmark).
    pub fn create_native(&self, params: &Params) -> Result<NativePolicy, NativeError> {
        let path = backend::params::model_path(params, backend::params::MODEL, "a safetensors path")?;
        let opts = NativeOptions {
            threads: backend::params::thread_count(params, THREADS)?,
            precision: backend::params::checked_choice(params, PRECISION)?,
            trace: params.get(TRACE),
            seed: backend::params::seed(params)?,
            isa: None,
            noise_scale: params.get(NOISE_SCALE) as f32,
        };
        let m = Model::load(path)?;
        let c = &m.config;
        let fed = c.layout_obs_dim();
        let path = path.display();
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
        &PARAMS
    }

    fn create(&self, params: &Params) -> Result<Box<dyn Policy>, PluginError> {
        Ok(Box::new(self.create_native(params)?))
    }
}
