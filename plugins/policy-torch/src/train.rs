//! DDPM training of the noise estimator (the released `1_model_train.py` recipe): t uniform in
//! 1..=T, y_t = sqrt(alpha_bar_t) y_0 + sqrt(1 - alpha_bar_t) eps, loss = MSE(eps_theta, eps);
//! Adam with a per-epoch cosine decay of the learning rate, a random 80/20 split at sample
//! level, validation every few epochs.

use crate::TorchError;
use crate::convert::model_from;
use crate::net::{TorchNet, matrix};
use std::time::Instant;
use tacdiff_diffusion_model::{Model, ModelConfig, Schedule};
use tch::nn::{self, OptimizerConfig, VarStore};
use tch::{Device, Kind, Tensor};

/// Training inputs and targets: rows of the network input (the current observation, then the
/// one `lag` ticks back, each in the model's layout: the paper's 18 values, or with the clock,
/// the pose or without the internal wrench as `ModelConfig` says) and the 6-value action
/// commanded at the current tick.
#[derive(Clone, Debug, Default)]
pub struct TrainingSet {
    /// Row-major [n, width].
    pub inputs: Vec<f32>,
    /// Row-major [n, 6].
    pub actions: Vec<f32>,
    /// The input layout (`ModelConfig::has_extra_inputs`); `None`: the paper's 36 values.
    pub layout: Option<ModelConfig>,
}

impl TrainingSet {
    /// An empty set whose rows follow `layout` (its clock, pose and internal-wrench choices).
    pub fn new(layout: &ModelConfig) -> Self {
        Self { layout: layout.has_extra_inputs().then(|| layout.clone()), ..Self::default() }
    }

    /// Values per row: 36, or the layout's input width.
    pub fn width(&self) -> usize {
        self.layout.as_ref().map_or(36, |l| 2 * l.layout_obs_dim())
    }

    /// Samples.
    pub fn len(&self) -> usize {
        self.actions.len() / 6
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// The rows' input layout in words ([`ModelConfig::inputs_in_words`]).
    pub fn inputs_in_words(&self) -> String {
        self.layout
            .as_ref()
            .map_or_else(|| ModelConfig::default().inputs_in_words(), ModelConfig::inputs_in_words)
    }

    /// Whether the rows need the episodes' poses.
    pub fn needs_pose(&self) -> bool {
        self.layout.as_ref().is_some_and(|l| l.pose)
    }

    /// Adds the ticks of one episode for which `keep` is true and that have `lag` ticks of
    /// history (the released data buffer pairs sample k with sample k - 6).
    ///
    /// With the clock, each observation carries its time since the episode's first kept
    /// tick (the hand-over) [s], at `fps` frames per second; with the pose, the `poses` of its
    /// tick (which must then be as many as the states).
    pub fn push_episode(
        &mut self,
        states: &[[f32; 18]],
        poses: &[[f32; 6]],
        actions: &[[f32; 6]],
        keep: &[bool],
        lag: usize,
        fps: f64,
    ) -> Result<(), TorchError> {
        let n = states.len().min(actions.len()).min(keep.len());
        if self.needs_pose() && poses.len() < n {
            return Err(TorchError::Option(format!(
                "{} poses for {n} frames: the model takes the pose",
                poses.len()
            )));
        }
        let start = keep.iter().position(|k| *k).unwrap_or(0);
        let clock = |k: usize| ((k as f64 - start as f64) / fps) as f32;
        let mut buf = [0.0f32; tacdiff_diffusion_model::MAX_INPUT_WIDTH];
        for k in lag..n {
            if !keep[k] {
                continue;
            }
            match &self.layout {
                None => {
                    self.inputs.extend_from_slice(&states[k]);
                    self.inputs.extend_from_slice(&states[k - lag]);
                }
                Some(l) => {
                    for j in [k, k - lag] {
                        let pose = poses.get(j).copied().unwrap_or_default();
                        let w = l.write_observation(&states[j], &pose, clock(j), &mut buf);
                        self.inputs.extend_from_slice(&buf[..w]);
                    }
                }
            }
            self.actions.extend_from_slice(&actions[k]);
        }
        Ok(())
    }

    /// Keeps every `stride`-th sample (a smaller set for a short budget).
    pub fn thin(&mut self, stride: usize) {
        if stride <= 1 {
            return;
        }
        let keep = |v: &Vec<f32>, w: usize| -> Vec<f32> {
            v.chunks_exact(w).step_by(stride).flatten().copied().collect()
        };
        self.inputs = keep(&self.inputs, self.width());
        self.actions = keep(&self.actions, 6);
    }
}

/// Training settings (defaults: the released script).
#[derive(Clone, Debug, PartialEq)]
pub struct TrainConfig {
    /// The network and sampler.
    pub model: ModelConfig,
    /// Planned epochs (1500); the cosine decay runs over them.
    pub epochs: usize,
    /// Minibatch size (4096).
    pub batch: usize,
    /// Initial learning rate (1e-3).
    pub lr: f64,
    /// Fraction of samples held out for validation (0.2).
    pub val_fraction: f64,
    /// Validate every this many epochs (5), and after the last.
    pub val_every: usize,
    /// Seed of the split, initialisation, batches and noise (42).
    pub seed: u64,
    /// Wall-clock budget [s]: after every epoch the planned epochs shrink to what still fits
    /// at the mean epoch time so far, so the learning-rate decay still completes.
    pub budget_s: Option<f64>,
    /// libtorch threads (0: libtorch's default).
    pub threads: usize,
    /// At most this many validation samples are scored (the rest of the split is unused).
    pub max_val_samples: usize,
    /// Start from these weights instead of a fresh initialisation (fine-tuning on more data,
    /// such as DAgger's). Its config must be `model`; its normalisation statistics are kept, so
    /// that the network keeps seeing its inputs and actions on the scale it learnt them.
    pub init: Option<Model>,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            model: ModelConfig::with_hidden(512),
            epochs: 1500,
            batch: 4096,
            lr: 1e-3,
            val_fraction: 0.2,
            val_every: 5,
            seed: 42,
            budget_s: None,
            threads: 0,
            max_val_samples: 65_536,
            init: None,
        }
    }
}

/// One epoch's figures.
#[derive(Clone, Debug, PartialEq)]
pub struct EpochRecord {
    /// 1-based epoch.
    pub epoch: usize,
    /// Optimiser steps so far.
    pub steps: usize,
    /// Learning rate used in this epoch.
    pub lr: f64,
    /// Mean training loss over the epoch's batches.
    pub train_loss: f64,
    /// Validation loss (fixed t and noise per sample), on validation epochs.
    pub val_loss: Option<f64>,
    /// Wall time since the start [s].
    pub wall_s: f64,
}

/// Progress, reported after every optimiser step.
#[derive(Clone, Copy, Debug)]
pub struct StepProgress {
    /// Current epoch (1-based) and planned epochs.
    pub epoch: usize,
    /// Planned epochs (may shrink once, under a budget).
    pub epochs: usize,
    /// Steps so far and steps per epoch.
    pub step: usize,
    /// Batches per epoch.
    pub steps_per_epoch: usize,
    /// This batch's loss.
    pub loss: f64,
    /// Latest validation loss.
    pub val_loss: Option<f64>,
}

/// What training produced.
#[derive(Debug)]
pub struct TrainOutcome {
    /// The trained weights (BatchNorm running statistics included).
    pub model: Model,
    /// One record per epoch.
    pub history: Vec<EpochRecord>,
    /// Training and validation sample counts.
    pub split: (usize, usize),
}

fn f64_of(t: &Tensor) -> Result<f64, TorchError> {
    f64::try_from(t).map_err(crate::torch)
}

/// Trains a model. `on_step` sees every step and `on_epoch` every finished epoch.
pub fn train(
    cfg: &TrainConfig,
    data: &TrainingSet,
    mut on_step: impl FnMut(&StepProgress),
    mut on_epoch: impl FnMut(&EpochRecord),
) -> Result<TrainOutcome, TorchError> {
    cfg.model.validate()?;
    let c = &cfg.model;
    if c.input_width() != data.width() || c.inputs_in_words() != data.inputs_in_words() || c.action_dim != 6 {
        return Err(TorchError::Unsupported(format!(
            "a {} -> {} model ({}) for rows of {} ({})",
            c.input_width(),
            c.action_dim,
            c.inputs_in_words(),
            data.width(),
            data.inputs_in_words()
        )));
    }
    if cfg.batch == 0 || cfg.epochs == 0 || cfg.val_every == 0 {
        return Err(TorchError::Option("batch, epochs and val_every must be positive".into()));
    }
    if !(cfg.lr.is_finite() && cfg.lr > 0.0) {
        return Err(TorchError::Option(format!("learning rate {} (must be > 0)", cfg.lr)));
    }
    if !(0.0..1.0).contains(&cfg.val_fraction) {
        return Err(TorchError::Option(format!("validation fraction {} (0 <= f < 1)", cfg.val_fraction)));
    }
    if let Some(m) = &cfg.init
        && m.config != *c
    {
        return Err(TorchError::Option(format!(
            "the initial model is a {} -> {} model of width {} ({}), the training asks for width {} ({})",
            m.config.input_width(),
            m.config.action_dim,
            m.config.hidden,
            m.config.inputs_in_words(),
            c.hidden,
            c.inputs_in_words()
        )));
    }
    let n = data.len();
    if data.inputs.len() != data.width() * n {
        return Err(TorchError::Input("training set: inputs and actions disagree in length".into()));
    }
    if let Some(i) = data.inputs.iter().chain(&data.actions).position(|v| !v.is_finite()) {
        return Err(TorchError::Input(format!("training set: value {i} is not finite")));
    }
    let n_val = ((n as f64) * cfg.val_fraction).round() as usize;
    let n_train = n - n_val;
    if n_train < 2 {
        return Err(TorchError::Input(format!("{n} samples: too few to train on")));
    }
    if cfg.threads > 0 {
        tch::set_num_threads(cfg.threads as i32);
    }
    tch::manual_seed(cfg.seed as i64);
    let start = Instant::now();

    let x_all = matrix(&data.inputs, data.width());
    let y_all = matrix(&data.actions, 6);
    let perm = Tensor::randperm(n as i64, (Kind::Int64, Device::Cpu));
    let (tr_idx, va_idx) = (perm.narrow(0, 0, n_train as i64), perm.narrow(0, n_train as i64, n_val as i64));
    let (mut x_tr, mut y_tr) = (x_all.index_select(0, &tr_idx), y_all.index_select(0, &tr_idx));
    let n_val_used = n_val.min(cfg.max_val_samples);
    let va_idx = va_idx.narrow(0, 0, n_val_used as i64);
    let (mut x_va, mut y_va) = (x_all.index_select(0, &va_idx), y_all.index_select(0, &va_idx));
    drop((x_all, y_all));

    // Normalisation (off in the released code): statistics of the training split only.
    let norm = if c.normalise {
        let stats = |t: &Tensor| -> Result<(Vec<f32>, Vec<f32>), TorchError> {
            let m = t.mean_dim(0, false, Kind::Float);
            let s = t.std_dim(0, false, false).clamp_min(1e-6);
            let v = |t: &Tensor| Vec::<f32>::try_from(t).map_err(crate::torch);
            Ok((v(&m)?, v(&s)?))
        };
        let ((om, os), (am, as_)) = match cfg.init.as_ref().and_then(|m| m.norm.as_ref()) {
            Some(n) => {
                ((n.obs_mean.clone(), n.obs_std.clone()), (n.action_mean.clone(), n.action_std.clone()))
            }
            None => (stats(&x_tr)?, stats(&y_tr)?),
        };
        let (omt, ost) = (Tensor::from_slice(&om), Tensor::from_slice(&os));
        let (amt, ast) = (Tensor::from_slice(&am), Tensor::from_slice(&as_));
        x_tr = (&x_tr - &omt) / &ost;
        x_va = (&x_va - &omt) / &ost;
        y_tr = (&y_tr - &amt) / &ast;
        y_va = (&y_va - &amt) / &ast;
        Some([om, os, am, as_])
    } else {
        None
    };

    let forward = ForwardProcess::new(c);
    let steps_t = c.steps as i64;
    // Validation: one fixed (t, eps) per sample, so successive figures compare.
    let va_t = Tensor::randint_low(1, steps_t + 1, [n_val_used as i64], (Kind::Int64, Device::Cpu));
    let va_eps = Tensor::randn([n_val_used as i64, 6], (Kind::Float, Device::Cpu));

    let vs = VarStore::new(Device::Cpu);
    let net = TorchNet::new(&vs.root(), c);
    if let Some(m) = &cfg.init {
        crate::convert::load_into(&vs, m)?;
    }
    let mut opt = nn::Adam::default().build(&vs, cfg.lr).map_err(crate::torch)?;
    let validate = |net: &TorchNet| -> Result<Option<f64>, TorchError> {
        if n_val_used == 0 {
            return Ok(None);
        }
        tch::no_grad(|| {
            let mut total = 0.0;
            let chunk = 16_384i64;
            let mut off = 0i64;
            while off < n_val_used as i64 {
                let len = chunk.min(n_val_used as i64 - off);
                let (x, y0) = (x_va.narrow(0, off, len), y_va.narrow(0, off, len));
                let (ti, eps) = (va_t.narrow(0, off, len), va_eps.narrow(0, off, len));
                let (yt, t_in) = forward.noisy(&y0, &ti, &eps);
                let pred = net.forward(&x, &yt, &t_in, false);
                total += f64_of(&(pred - eps).square().sum(Kind::Double))?;
                off += len;
            }
            Ok(Some(total / (n_val_used as f64 * 6.0)))
        })
    };

    let steps_per_epoch = n_train.div_ceil(cfg.batch);
    let mut planned = cfg.epochs;
    let mut history = Vec::new();
    let mut step = 0usize;
    let mut last_val = None;
    let mut epoch = 0usize;
    while epoch < planned {
        epoch += 1;
        let lr = 0.5 * cfg.lr * (1.0 + (std::f64::consts::PI * (epoch - 1) as f64 / planned as f64).cos());
        opt.set_lr(lr);
        let order = Tensor::randperm(n_train as i64, (Kind::Int64, Device::Cpu));
        let mut sum = 0.0;
        for b in 0..steps_per_epoch {
            let off = (b * cfg.batch) as i64;
            let len = (cfg.batch as i64).min(n_train as i64 - off);
            let idx = order.narrow(0, off, len);
            let (x, y0) = (x_tr.index_select(0, &idx), y_tr.index_select(0, &idx));
            let ti = Tensor::randint_low(1, steps_t + 1, [len], (Kind::Int64, Device::Cpu));
            let eps = Tensor::randn([len, 6], (Kind::Float, Device::Cpu));
            let (yt, t_in) = forward.noisy(&y0, &ti, &eps);
            // A batch of one has no batch statistics: skip it (the released loader drops nothing,
            // but PyTorch raises there too).
            if len < 2 {
                continue;
            }
            let loss = (net.forward(&x, &yt, &t_in, true) - eps).square().mean(Kind::Float);
            opt.backward_step(&loss);
            let l = f64_of(&loss)?;
            if !l.is_finite() {
                return Err(crate::TorchEngineError::NonFiniteLoss(l).into());
            }
            sum += l;
            step += 1;
            on_step(&StepProgress {
                epoch,
                epochs: planned,
                step,
                steps_per_epoch,
                loss: l,
                val_loss: last_val,
            });
        }
        if let Some(budget) = cfg.budget_s {
            // Re-planned after every epoch from the mean epoch time so far, so that a machine
            // that slows down mid-run still ends near the budget with the decay completed.
            let elapsed = start.elapsed().as_secs_f64();
            let per_epoch = (elapsed / epoch as f64).max(1e-6);
            let more = ((budget - elapsed) / per_epoch).floor().max(0.0) as usize;
            planned = planned.min(epoch + more).max(epoch);
        }
        let val =
            if epoch.is_multiple_of(cfg.val_every) || epoch == planned { validate(&net)? } else { None };
        if val.is_some() {
            last_val = val;
        }
        let rec = EpochRecord {
            epoch,
            steps: step,
            lr,
            train_loss: sum / steps_per_epoch as f64,
            val_loss: val,
            wall_s: start.elapsed().as_secs_f64(),
        };
        on_epoch(&rec);
        history.push(rec);
    }
    let model = model_from(&vs, c, norm)?;
    Ok(TrainOutcome { model, history, split: (n_train, n_val) })
}

/// The forward (noising) process of the schedule: y_t = sqrt(alpha_bar_t) y_0 +
/// sqrt(1 - alpha_bar_t) eps, coefficients computed in f64.
struct ForwardProcess {
    sqrt_ab: Tensor,
    sqrt_1m: Tensor,
    steps: f64,
}

impl ForwardProcess {
    fn new(c: &ModelConfig) -> Self {
        let ab = Schedule::new(c).alpha_bar;
        let table =
            |f: &dyn Fn(f64) -> f64| Tensor::from_slice(&ab.iter().map(|a| f(*a) as f32).collect::<Vec<_>>());
        Self { sqrt_ab: table(&f64::sqrt), sqrt_1m: table(&|a| (1.0 - a).sqrt()), steps: c.steps as f64 }
    }

    /// y_t and the network's time input t / T for schedule indices `ti` [B].
    fn noisy(&self, y0: &Tensor, ti: &Tensor, eps: &Tensor) -> (Tensor, Tensor) {
        let a = self.sqrt_ab.index_select(0, ti).unsqueeze(1);
        let b = self.sqrt_1m.index_select(0, ti).unsqueeze(1);
        let t_in = (ti.to_kind(Kind::Float) / self.steps).unsqueeze(1);
        (y0 * a + eps * b, t_in)
    }
}

/// The loss of `model` on fixed-seed noise over the given samples (used by tests to compare a
/// trained model against an untrained one on held-out data).
pub fn denoising_loss(model: &Model, data: &TrainingSet, seed: u64) -> Result<f64, TorchError> {
    let c = &model.config;
    let vs = VarStore::new(Device::Cpu);
    let net = TorchNet::new(&vs.root(), c);
    crate::convert::load_into(&vs, model)?;
    tch::manual_seed(seed as i64);
    let n = data.len() as i64;
    let mut x = matrix(&data.inputs, 36);
    let mut y0 = matrix(&data.actions, 6);
    if let Some(nm) = &model.norm {
        x = (x - Tensor::from_slice(&nm.obs_mean)) / Tensor::from_slice(&nm.obs_std);
        y0 = (y0 - Tensor::from_slice(&nm.action_mean)) / Tensor::from_slice(&nm.action_std);
    }
    let ti = Tensor::randint_low(1, c.steps as i64 + 1, [n], (Kind::Int64, Device::Cpu));
    let eps = Tensor::randn([n, 6], (Kind::Float, Device::Cpu));
    let (yt, t_in) = ForwardProcess::new(c).noisy(&y0, &ti, &eps);
    tch::no_grad(|| f64_of(&(net.forward(&x, &yt, &t_in, false) - eps).square().mean(Kind::Float)))
}
