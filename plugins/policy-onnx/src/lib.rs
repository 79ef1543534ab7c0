//! The `onnx` policy backend: TacDiffusion's sampler run by ONNX Runtime 1.31 through `ort`
//! (2.0.0-rc.15, `load-dynamic`).
//!
//! The ONNX Runtime library is opened at run time, from (first found): the `library` parameter,
//! `ORT_DYLIB_PATH`, or the project's onnxruntime wheel environment
//! (`.runtime/onnx/venv/...` or `.runtime/onnx/...`, then
//! `lib/python3.11/site-packages/onnxruntime/capi/libonnxruntime.so.1.31.1`, looked up from the
//! working directory and from the source tree). Without it, [`OnnxPolicy`] construction returns
//! [`OnnxEngineError::Library`] naming the paths tried (ort's dlopen panic is caught as well).
//!
//! `model` may be
//! - a safetensors model (config JSON beside it): its sampler is exported in memory with
//!   `tacdiff_diffusion_model::export::sampler_graph` (noise as an input), so the same seed gives
//!   the same action as the `native` backend and the reference sampler, to rounding;
//! - an `.onnx` file with inputs `input` [1, 36] and, optionally, `noise` [1, L] (tacdiff's
//!   export). A graph without a `noise` input (the authors' release, which draws its noise
//!   inside with `RandomNormalLike`) runs too, but `reset(seed)` cannot make it reproducible.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use tacdiff_core::observation::PolicyInput;
use tacdiff_core::params::{Param, ParamSpec, Params, concat};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::policy::{Policy, PolicyFactory, PolicyOutput};
use tacdiff_diffusion_model::backend::{self, BackendError, EngineError, NoiseStream, io};
use tacdiff_diffusion_model::export::sampler_graph;
use tacdiff_diffusion_model::{Model, Schedule};
use thiserror::Error;

use ort::environment::Environment;
use ort::session::Session;
use ort::session::builder::GraphOptimizationLevel;
use ort::value::{TensorRef, ValueType};

/// The library file of the onnxruntime==1.31.1 wheel.
pub const LIBRARY_FILE: &str = "libonnxruntime.so.1.31.1";
/// Its place inside a Python 3.11 virtual environment.
pub const LIBRARY_IN_VENV: &str = "lib/python3.11/site-packages/onnxruntime/capi/libonnxruntime.so.1.31.1";

/// Errors of the ONNX backend: the shared ones, and ONNX Runtime's.
pub type OnnxError = BackendError<OnnxEngineError>;

/// What fails in ONNX Runtime.
#[derive(Debug, Error)]
pub enum OnnxEngineError {
    /// The ONNX Runtime library could not be found or loaded.
    #[error("ONNX Runtime is unavailable: {0}")]
    Library(String),
    /// ONNX Runtime refused the graph or failed to run it.
    #[error("ONNX Runtime: {what}: {source}")]
    Runtime {
        /// The step (or the graph file).
        what: String,
        /// ONNX Runtime's (or the file check's) reason.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

impl EngineError for OnnxEngineError {
    fn into_plugin_error(self) -> PluginError {
        match self {
            Self::Library(_) => PluginError::Load { path: "onnxruntime".into(), reason: self.to_string() },
            Self::Runtime { .. } => PluginError::from_cause(self),
        }
    }
}

impl From<OnnxEngineError> for OnnxError {
    fn from(e: OnnxEngineError) -> Self {
        BackendError::Engine(e)
    }
}

fn unavailable(reason: String) -> OnnxError {
    OnnxEngineError::Library(reason).into()
}

/// ONNX Runtime's error at step `what` (builder errors carry the builder: dropped here).
fn rt<E: Into<ort::Error>>(what: &'static str) -> impl FnOnce(E) -> OnnxError {
    move |e| OnnxEngineError::Runtime { what: what.into(), source: Box::new(e.into()) }.into()
}

/// The library paths tried when neither the `library` parameter nor `ORT_DYLIB_PATH` is set.
pub fn default_library_candidates() -> Vec<PathBuf> {
    let mut roots = Vec::new();
    if let Ok(cwd) = std::env::current_dir() {
        roots.push(cwd);
    }
    roots.push(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.."));
    let mut out = Vec::new();
    for r in roots {
        out.push(r.join(".runtime/onnx/venv").join(LIBRARY_IN_VENV));
        out.push(r.join(".runtime/onnx").join(LIBRARY_IN_VENV));
    }
    out
}

/// Resolves the library: `explicit`, else `ORT_DYLIB_PATH`, else the first existing default.
pub fn find_library(explicit: Option<&Path>) -> Result<PathBuf, OnnxError> {
    let (tried, from): (Vec<PathBuf>, &str) = match explicit {
        Some(p) => (vec![p.to_path_buf()], "the `library` parameter"),
        None => match std::env::var_os("ORT_DYLIB_PATH") {
            Some(p) if !p.is_empty() => (vec![PathBuf::from(p)], "ORT_DYLIB_PATH"),
            _ => (default_library_candidates(), "the default locations"),
        },
    };
    if let Some(p) = tried.iter().find(|p| p.is_file()) {
        return Ok(p.clone());
    }
    let list: Vec<String> = tried.iter().map(|p| p.display().to_string()).collect();
    Err(unavailable(format!(
        "{LIBRARY_FILE} not found (from {from}: {}); run core/diffusion-model/scripts/setup-onnxruntime.sh \
         or set ORT_DYLIB_PATH",
        list.join(", ")
    )))
}

/// The process's ONNX Runtime environment (ort allows one per process) and the library it
/// was loaded from.
static ENV: Mutex<Option<(PathBuf, Environment)>> = Mutex::new(None);

fn panic_text(p: Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<String>()
        .cloned()
        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "unknown panic".into())
}

/// Loads the library (once per process) and returns the environment and its library path.
pub fn environment(library: Option<&Path>) -> Result<(PathBuf, Environment), OnnxError> {
    let mut g = ENV.lock().map_err(|_| unavailable("environment lock poisoned".into()))?;
    if let Some((p, e)) = g.as_ref() {
        // ort binds one library per process: a second, different one would be silently ignored.
        if let Some(asked) = library {
            let same = |a: &Path, b: &Path| {
                a == b || a.canonicalize().ok().zip(b.canonicalize().ok()).is_some_and(|(x, y)| x == y)
            };
            if !same(asked, p) {
                return Err(unavailable(format!(
                    "ONNX Runtime is already loaded from {} in this process, so {} cannot be used as well; \
                     give every onnx policy of a run the same `library` (or none)",
                    p.display(),
                    asked.display()
                )));
            }
        }
        return Ok((p.clone(), e.clone()));
    }
    let path = find_library(library)?;
    let p2 = path.clone();
    let built = std::panic::catch_unwind(move || -> Result<Environment, OnnxError> {
        let b = ort::init_from(&p2).map_err(|e| unavailable(e.to_string()))?;
        b.with_name("tacdiff").build().map_err(|e| unavailable(format!("{}: {e}", p2.display())))
    })
    .map_err(|p| unavailable(format!("{}: loading panicked: {}", path.display(), panic_text(p))))??;
    *g = Some((path.clone(), built.clone()));
    Ok((path, built))
}

/// How to run the graph.
#[derive(Clone, Debug, PartialEq)]
pub struct OnnxOptions {
    /// Noise seed.
    pub seed: u64,
    /// ONNX Runtime intra-op threads.
    pub threads: usize,
    /// The library (None: `ORT_DYLIB_PATH` or the defaults).
    pub library: Option<PathBuf>,
    /// Apply ONNX Runtime's graph optimisations (level 3); false disables them.
    pub optimise: bool,
}

impl Default for OnnxOptions {
    fn default() -> Self {
        Self { seed: 0, threads: 1, library: None, optimise: true }
    }
}

/// A TacDiffusion policy run by ONNX Runtime.
pub struct OnnxPolicy {
    session: Session,
    noise: NoiseStream,
    input: Vec<f32>,
    has_noise: bool,
    library: PathBuf,
}

enum Source<'a> {
    File(&'a Path),
    Memory(Vec<u8>),
}

impl OnnxPolicy {
    /// Loads `path`: a safetensors model (exported in memory) or an `.onnx` file.
    pub fn load(path: &Path, opts: &OnnxOptions) -> Result<Self, OnnxError> {
        let is_onnx = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("onnx"));
        if is_onnx {
            Self::build(Source::File(path), opts)
        } else {
            let m = Model::load(path)?;
            Self::from_model(&m, opts)
        }
    }

    /// Exports `model`'s sampler in memory and opens it.
    pub fn from_model(model: &Model, opts: &OnnxOptions) -> Result<Self, OnnxError> {
        let c = &model.config;
        io::check_paper_shape(c)?;
        let g = sampler_graph(model, &Schedule::new(c))?;
        let bytes = protobuf_bytes(&g)?;
        Self::build(Source::Memory(bytes), opts)
    }

    fn build(src: Source<'_>, opts: &OnnxOptions) -> Result<Self, OnnxError> {
        if !(1..=64).contains(&opts.threads) {
            return Err(OnnxError::Option(format!("threads = {} (1..=64)", opts.threads)));
        }
        let (library, env) = environment(opts.library.as_deref())?;
        let level =
            if opts.optimise { GraphOptimizationLevel::Level3 } else { GraphOptimizationLevel::Disable };
        let b = Session::builder(&env).map_err(rt("session builder"))?;
        let b = b.with_optimization_level(level).map_err(rt("optimisation level"))?;
        let b = b.with_intra_threads(opts.threads).map_err(rt("intra-op threads"))?;
        let mut b = b.with_inter_threads(1).map_err(rt("inter-op threads"))?;
        let session = match src {
            Source::File(p) => {
                // ONNX Runtime reads the file itself: a FIFO or a device would block it.
                let file = |e| -> OnnxError {
                    OnnxEngineError::Runtime { what: p.display().to_string(), source: e }.into()
                };
                tacdiff_core::files::check_regular(p, tacdiff_core::files::MODEL_FILE_MAX_BYTES)
                    .map_err(|e| file(Box::new(e)))?;
                b.commit_from_file(p).map_err(|e| file(Box::new(e)))?
            }
            Source::Memory(bytes) => b.commit_from_memory(&bytes).map_err(rt("exported graph"))?,
        };
        let mut has_input = false;
        let mut noise_len = None;
        for i in session.inputs() {
            let dims: Option<Vec<i64>> = match i.dtype() {
                ValueType::Tensor { shape, .. } => Some(shape.to_vec()),
                _ => None,
            };
            match (i.name(), dims.as_deref()) {
                ("input", Some([_, 36])) => has_input = true,
                ("noise", Some([_, l])) if *l > 0 => noise_len = Some(*l as usize),
                (name, d) => {
                    return Err(OnnxError::Unsupported(format!(
                        "graph input `{name}` with shape {d:?} (expected `input` [1, 36] and optionally `noise` [1, L])"
                    )));
                }
            }
        }
        if !has_input {
            return Err(OnnxError::Unsupported("the graph has no input `input` [1, 36]".into()));
        }
        if session.outputs().len() != 1 {
            return Err(OnnxError::Unsupported(format!(
                "{} graph outputs (expected 1)",
                session.outputs().len()
            )));
        }
        Ok(Self {
            session,
            noise: NoiseStream::new(opts.seed, noise_len.unwrap_or(0)),
            input: vec![0.0; 36],
            has_noise: noise_len.is_some(),
            library,
        })
    }

    /// The library in use.
    pub fn library(&self) -> &Path {
        &self.library
    }

    /// Values of the `noise` input (0 when the graph draws its own noise).
    pub fn noise_len(&self) -> usize {
        self.noise.len()
    }

    /// Reseeds the noise.
    pub fn reseed(&mut self, seed: u64) {
        self.noise.reseed(seed);
    }

    /// One action with noise from the policy's generator.
    pub fn act_slice(&mut self, obs: &[f32]) -> Result<[f32; 6], OnnxError> {
        let mut noise = std::mem::take(&mut self.noise);
        let r = self.run(obs, noise.draw());
        self.noise = noise;
        r
    }

    /// One action with the given noise (layout of `tacdiff_diffusion_model::noise`).
    pub fn act_with_noise(&mut self, obs: &[f32], noise: &[f32]) -> Result<[f32; 6], OnnxError> {
        if !self.has_noise {
            return Err(OnnxError::Unsupported("the graph has no `noise` input".into()));
        }
        io::check_noise_len(noise, self.noise.len())?;
        self.run(obs, noise)
    }

    fn run(&mut self, obs: &[f32], noise: &[f32]) -> Result<[f32; 6], OnnxError> {
        io::check_observation(obs, self.input.len())?;
        self.input.copy_from_slice(obs);
        let x = TensorRef::from_array_view(([1usize, 36], &self.input[..])).map_err(rt("input tensor"))?;
        let outputs = if self.has_noise {
            let n = TensorRef::from_array_view(([1usize, noise.len()], noise)).map_err(rt("noise tensor"))?;
            self.session.run(ort::inputs!["input" => x, "noise" => n]).map_err(rt("run"))?
        } else {
            self.session.run(ort::inputs!["input" => x]).map_err(rt("run"))?
        };
        let (_, data) = outputs[0].try_extract_tensor::<f32>().map_err(rt("output"))?;
        io::policy_action(data)
    }
}

fn protobuf_bytes(g: &tacdiff_diffusion_model::export::OnnxModel) -> Result<Vec<u8>, OnnxError> {
    tacdiff_diffusion_model::export::to_bytes(g).map_err(OnnxError::Model)
}

impl Policy for OnnxPolicy {
    fn reset(&mut self, seed: u64) {
        self.reseed(seed);
    }

    fn act(&mut self, input: &PolicyInput) -> Result<PolicyOutput, PluginError> {
        Ok(self.act_slice(input)?)
    }
}

/// Builds `onnx` policies.
pub struct OnnxFactory;

const MODEL: Param<str> = backend::params::MODEL.with_doc(
    "A safetensors model (config JSON beside it; its sampler is exported to ONNX in memory) or an .onnx graph with inputs `input` [1, 36] and optionally `noise` [1, L].",
);
const THREADS: Param<i64> = backend::params::threads(64.0, "ONNX Runtime intra-op threads.");
const LIBRARY: Param<str> = Param::text(
    "library",
    Some(""),
    "Path of libonnxruntime.so.1.31.1 (empty: ORT_DYLIB_PATH, else the project's .runtime/onnx environment).",
);
const NO_OPTIMISE: Param<bool> =
    Param::flag("no_optimise", false, "Disable ONNX Runtime's graph optimisations.");
const SHARED: &[ParamSpec] = &[MODEL.spec(), backend::params::SEED.spec(), THREADS.spec()];
const OWN: &[ParamSpec] = &[LIBRARY.spec(), NO_OPTIMISE.spec()];
const PARAMS: [ParamSpec; SHARED.len() + OWN.len()] = concat(&[SHARED, OWN]);

impl OnnxFactory {
    /// Builds an [`OnnxPolicy`] (the concrete type).
    pub fn create_onnx(&self, params: &Params) -> Result<OnnxPolicy, OnnxError> {
        let path = backend::params::model_path(params, MODEL, "a safetensors or .onnx path")?;
        let lib = params.get(LIBRARY);
        let opts = OnnxOptions {
            seed: backend::params::seed(params)?,
            threads: backend::params::thread_count(params, THREADS)?,
            library: (!lib.is_empty()).then(|| PathBuf::from(lib)),
            optimise: !params.get(NO_OPTIMISE),
        };
        OnnxPolicy::load(path, &opts)
    }
}

impl PolicyFactory for OnnxFactory {
    fn name(&self) -> &str {
        "onnx"
    }

    fn description(&self) -> &str {
        "TacDiffusion sampler run by ONNX Runtime 1.31 (library loaded at run time)"
    }

    fn params(&self) -> &[ParamSpec] {
        &PARAMS
    }

    fn create(&self, params: &Params) -> Result<Box<dyn Policy>, PluginError> {
        Ok(Box::new(self.create_onnx(params)?))
    }
}
