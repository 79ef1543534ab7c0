//! Command-line interface.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

/// Most parallel workers `--jobs` accepts (each holds a simulator and a policy).
pub const MAX_JOBS: usize = 64;

fn parse_count(s: &str, max: usize, what: &str) -> Result<usize, String> {
    let n: usize = s.trim().parse().map_err(|_| format!("`{s}` is not a whole number"))?;
    if n == 0 || n > max {
        return Err(format!("{what} must be 1..={max}, got {n}"));
    }
    Ok(n)
}

fn parse_jobs(s: &str) -> Result<usize, String> {
    parse_count(s, MAX_JOBS, "the number of parallel workers")
}

fn parse_eval_samples(s: &str) -> Result<usize, String> {
    parse_count(s, 1_000_000, "the number of sampled actions")
}

/// A finite number in (0, max].
fn parse_range(s: &str, max: f64, what: &str) -> Result<f64, String> {
    let x: f64 = s.trim().parse().map_err(|_| format!("`{s}` is not a number"))?;
    if !(x.is_finite() && x > 0.0 && x <= max) {
        return Err(format!("{what} must be a finite number in (0, {max}], got {x}"));
    }
    Ok(x)
}

/// A fraction in [0, 1].
fn parse_rate(s: &str) -> Result<f64, String> {
    let x: f64 = s.trim().parse().map_err(|_| format!("`{s}` is not a number"))?;
    if !(0.0..=1.0).contains(&x) {
        return Err(format!("the success rate must be a fraction in [0, 1] (0.9 for 90 %), got {x}"));
    }
    Ok(x)
}

fn parse_bench_seconds(s: &str) -> Result<f64, String> {
    parse_range(s, 3600.0, "seconds of timing")
}

fn parse_sigma(s: &str) -> Result<f64, String> {
    parse_range(s, 1.0, "the step size (a fraction of each range)")
}

fn parse_lr(s: &str) -> Result<f64, String> {
    parse_range(s, 1.0, "the learning rate")
}

fn parse_budget(s: &str) -> Result<f64, String> {
    parse_range(s, 30.0 * 86_400.0, "the budget in seconds")
}

fn parse_window(s: &str) -> Result<f64, String> {
    parse_range(s, 3600.0, "the window in seconds")
}

/// Force-domain robot skills: behaviour trees, diffusion policies and a 1 kHz impedance executor.
///
/// A task file (YAML) names a robot driver, an object and hole, a behaviour tree, a policy and a
/// filter. `tacdiff run` executes it on the shared 1 kHz Cartesian impedance executor, in
/// simulation (virtual time) or on a real robot (real time).
#[derive(Debug, Parser)]
#[command(name = "tacdiff", version, propagate_version = true)]
pub struct Cli {
    /// More logging on stderr: -v trial starts and ends and plugin libraries loaded, -vv also
    /// the tree's node transitions of each trial (logged after the trial), -vvv everything.
    /// RUST_LOG overrides (for example RUST_LOG=tacdiff=debug,ort=info).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    pub verbose: u8,
    /// Less logging: errors only (no warnings).
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    pub quiet: bool,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Check task and tree files without running anything. Errors print as FILE:LINE:COL: message;
    /// exit status 2 when any file is invalid.
    Validate {
        /// Task or tree files (a tree file has a `root:` key).
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Also load external plugin libraries (the tasks' `plugins:` and TACDIFF_PLUGIN_PATH),
        /// which runs their code, and check the parameters of the plugins they provide. Without
        /// it a library is only checked to be a file, and a plugin only a library could provide
        /// is a warning: not checked.
        #[arg(long)]
        load_plugins: bool,
    },
    /// Run a task's trials and print a summary.
    ///
    /// Trial k uses seed S + k. Exit status 0, or 1 when a trial could not run, when every trial
    /// ended in an error, or when the success rate is below --min-success; 2 for an invalid task.
    /// Examples:
    ///   tacdiff run trees/tasks/cuboid-expert.yaml --trials 20
    ///   tacdiff run trees/tasks/cuboid-expert.yaml --trials 20 --min-success 0.9   # a CI gate
    ///   tacdiff -vv run trees/tasks/cuboid-expert.yaml --trials 1   # each trial's node transitions
    ///   tacdiff run task.yaml --set policy.rate_hz=141.8 --set filter.plugin=hold --json
    Run {
        /// The task file.
        task: PathBuf,
        /// Number of trials (default: the task's `trials`).
        #[arg(long)]
        trials: Option<u32>,
        /// Base seed (default: the task's `seed`).
        #[arg(long)]
        seed: Option<u64>,
        /// Override a task field: KEY=VALUE with a dotted key (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Parallel workers, each with its own driver (simulation only; 1..=64).
        #[arg(long, default_value_t = 1, value_parser = parse_jobs)]
        jobs: usize,
        /// Write a per-tick CSV trace of each trial into this folder (trace-seed-K.csv, with
        /// the trial's summary beside it as trace-seed-K.json); `tacdiff trace plot` draws one.
        #[arg(long, value_name = "DIR")]
        trace: Option<PathBuf>,
        /// Print a JSON summary instead of the table.
        #[arg(long)]
        json: bool,
        /// Write a Rerun recording of each trial (FILE-seed-S.rrd when there are several): the
        /// TCP, peg and hole in 3D, the wrenches as arrows and time series, depth, stiffness,
        /// the active primitive and every tree node's status. Open it with `rerun FILE.rrd`
        /// (from .runtime/rerun/venv, made by `.ci/setup`); see doc/rerun.md.
        #[arg(long, value_name = "FILE.rrd", conflicts_with = "rerun_connect")]
        rerun: Option<PathBuf>,
        /// Send each trial's recording, when the trial ends, to a running Rerun viewer:
        /// HOST:PORT (a viewer started with `rerun` listens on 127.0.0.1:9876) or a
        /// rerun+http:// URL.
        #[arg(long, value_name = "ADDR")]
        rerun_connect: Option<String>,
        /// Fail (exit 1) when fewer than this fraction of the trials succeed, 0..=1; trials that
        /// could not run count as failures.
        #[arg(long, value_name = "RATE", value_parser = parse_rate)]
        min_success: Option<f64>,
    },
    /// Tune the expert's parameters by CMA-ES over seeded trials; cost time/15 on success,
    /// 1 + pose error on failure. The search space follows the tree: an `expert_insert` action
    /// gives the reference's 18 (6 amplitudes, 5 frequencies, 5 phases, 2 stiffnesses), a
    /// `corner_insert` action (the shipped expert) 12 of its timings, offsets and forces.
    /// Prints the best parameters as YAML (the action's `params:`, named as in the tree), or with
    /// --out writes a task and its tree that run as they are. Example:
    ///   tacdiff optimize trees/tasks/cuboid-expert.yaml --generations 20 --population 12 --out best.yaml
    ///   tacdiff run best.yaml --trials 100   # the tuned tree is best.tree.yaml
    Optimize {
        /// The task file (its tree must contain an `expert_insert` or `corner_insert` action).
        task: PathBuf,
        /// Override a task field: KEY=VALUE with a dotted key (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// CMA-ES generations (updates).
        #[arg(long, default_value_t = 20)]
        generations: usize,
        /// Candidates per generation.
        #[arg(long, default_value_t = 12)]
        population: usize,
        /// Seeded trials per candidate.
        #[arg(long, default_value_t = 4)]
        seeds: usize,
        /// First seed of the trials (below the evaluation seeds, which start at 100,000).
        #[arg(long, default_value_t = 1000)]
        base_seed: u64,
        /// Parallel workers (1..=64).
        #[arg(long, default_value_t = 2, value_parser = parse_jobs)]
        jobs: usize,
        /// Initial CMA-ES step size, as a fraction of each parameter's range.
        #[arg(long, default_value_t = 0.15, value_parser = parse_sigma)]
        sigma: f64,
        /// Write a task file here that runs the tuned skill as is (`tacdiff run FILE`): the task
        /// with its tree replaced by STEM.tree.yaml beside it (the task's tree file, the tuned
        /// action's parameters set); paths in both are rewritten to resolve from FILE's folder.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
    /// Run an evaluation grid (policies x objects x seeded hole poses x trials) and write
    /// results.csv, report.md (the paper's success table with its numbers beside each cell,
    /// times, efficiency, filter ablation, success against the inference rate, end reasons) and
    /// PNG plots into DIR.
    ///
    /// Each finished trial is stored at once: a rerun after a kill continues, never counting a
    /// trial twice; a rerun with a changed config is refused unless --restart. `--shard I/N` runs
    /// a deterministic slice (unit k of the grid belongs to shard k mod N), for a Slurm array or
    /// a Kubernetes indexed Job; `tacdiff experiment merge` joins the shards. Examples:
    ///   tacdiff experiment trees/experiments/smoke.yaml --out out/smoke --jobs 2
    ///   tacdiff experiment trees/experiments/paper.yaml --out out/paper-3 --shard 3/8
    ///   tacdiff experiment merge out/paper-* --out out/paper
    #[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
    Experiment {
        /// `merge`: join shards.
        #[command(subcommand)]
        action: Option<ExperimentCommand>,
        /// The experiment config (YAML), e.g. trees/experiments/smoke.yaml.
        #[arg(required = true)]
        config: Option<PathBuf>,
        /// The output folder (created, or continued).
        #[arg(long, value_name = "DIR", required = true)]
        out: Option<PathBuf>,
        /// Parallel workers (1..=64).
        #[arg(long, default_value_t = 1, value_parser = parse_jobs)]
        jobs: usize,
        /// Run only slice I of N (0 <= I < N), e.g. --shard $SLURM_ARRAY_TASK_ID/8.
        #[arg(long, value_name = "I/N")]
        shard: Option<String>,
        /// Delete the results already in DIR (of any config) and start over.
        #[arg(long)]
        restart: bool,
    },
    /// Record expert demonstrations into a LeRobot v3.0 dataset (Parquet, one frame per 1 kHz tick).
    ///
    /// Episode k runs from seed S + k (`--seed`, default 0: demonstrations use seeds below 100,000,
    /// which the task files keep for evaluation); failed episodes are kept and marked. Rerunning on
    /// the same folder continues where it stopped (an interrupted run loses at most the episodes in
    /// progress). Example:
    ///   tacdiff collect trees/tasks/cuboid-expert.yaml --episodes 1500 --out out/cuboid-demos --jobs 2
    Collect {
        /// The task file.
        task: PathBuf,
        /// Episodes the dataset should hold (those already in DIR count).
        #[arg(long)]
        episodes: u64,
        /// The dataset folder (created, or continued).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Delete the dataset already in DIR (data files and the staged episodes of an
        /// interrupted run) and start over; without it, a dataset of other settings is refused.
        #[arg(long)]
        restart: bool,
        /// Parallel workers, each with its own driver (simulation only; 1..=64).
        #[arg(long, default_value_t = 1, value_parser = parse_jobs)]
        jobs: usize,
        /// Override a task field: KEY=VALUE with a dotted key (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// First episode's seed [default: 0, or a `--set seed=` given]; the task's own `seed` is
        /// the evaluation range, from 100,000.
        #[arg(long)]
        seed: Option<u64>,
        /// Also record the equivalent action a_eq (column `action.equivalent`) for this policy
        /// tree: the feed-forward under which its `policy_insert` (its set-point, stiffness and
        /// damping) sends the expert's whole commanded wrench. The tree's task variables are the
        /// collected task's. Example: --equivalent-for trees/diffusion-insertion.yaml
        #[arg(long, value_name = "TREE")]
        equivalent_for: Option<PathBuf>,
        /// Let the task's own tree drive (a diffusion task: the learned policy acts) and label
        /// `action.equivalent` with this expert tree's command instead, ticked beside it on the
        /// same states and never driving: what the expert would have sent from the states the
        /// policy reaches (DAgger). Needs --equivalent-for; train with --include-failed, since
        /// the policy's failures are the states to learn from, and skip the `hold` rows of its
        /// stops. Example: --labels-from trees/expert-insertion.yaml
        #[arg(long, value_name = "TREE", requires = "equivalent_for")]
        labels_from: Option<PathBuf>,
        /// Add a random wrench to the executed command, so the demonstrations show the expert
        /// correcting states it would not reach undisturbed (DART-style data for imitation):
        /// six amplitudes fx,fy,fz [N], tx,ty,tz [Nm] in the TCP frame. Each episode draws a
        /// scale in [0, 1]; the wrench ramps between targets drawn uniformly within the scaled
        /// amplitudes every --disturb-period. a_eq stays the undisturbed command (use with
        /// --equivalent-for and train on `--action equivalent`). Example: --disturb 3,3,2,0.3,0.3,0.1
        #[arg(long, value_name = "FX,FY,FZ,TX,TY,TZ", value_parser = parse_amplitudes)]
        disturb: Option<[f64; 6]>,
        /// Time between two drawn disturbance targets [s].
        #[arg(long, value_name = "S", default_value_t = 0.2, requires = "disturb", value_parser = parse_period)]
        disturb_period: f64,
        /// Primitives during which no disturbance is added (comma-separated registry names).
        #[arg(
            long,
            value_name = "NAMES",
            default_value = "approach,contact",
            value_delimiter = ',',
            requires = "disturb"
        )]
        disturb_skip: Vec<String>,
    },
    /// Train the diffusion policy's noise estimator (DDPM, libtorch on the CPU) on a recorded
    /// dataset.
    ///
    /// Writes MODEL_DIR/model.safetensors with model.json (the config), model.onnx (the
    /// whole sampler, noise as an input), model-step.onnx (one estimator call), loss.csv,
    /// loss.png and train.json. Defaults are the released script's (1500 epochs, batch 4096,
    /// lr 1e-3 with cosine decay, 80/20 split, validation every 5 epochs, seed 42); `--budget`
    /// shrinks the planned epochs after each epoch so that the run fits, decay included.
    /// Examples:
    ///   tacdiff train --data out/cuboid-demos --neurons 512 --out models/df3
    ///   tacdiff train --data out/cuboid-demos --neurons 128 --out models/df1 --budget 600 --max-samples 400000
    Train(TrainArgs),
    /// Inspect a recorded dataset: summary, or a plot of one episode.
    Dataset {
        /// What to do.
        #[command(subcommand)]
        action: DatasetCommand,
    },
    /// Inspect a per-tick trace CSV of `tacdiff run --trace DIR`.
    Trace {
        /// What to do.
        #[command(subcommand)]
        action: TraceCommand,
    },
    /// Benchmarks (speed is measured here, never in tests).
    Bench {
        /// What to measure.
        #[command(subcommand)]
        what: BenchCommand,
    },
    /// Diffusion models: evaluate one on an observation.
    Model {
        /// What to do.
        #[command(subcommand)]
        action: ModelCommand,
    },
    /// List the plugins: built-in and those found on TACDIFF_PLUGIN_PATH.
    Plugins {
        /// As JSON: a list of {name, kind, api_version, source}.
        #[arg(long)]
        json: bool,
        /// Also load these plugin libraries.
        #[arg(long = "load", value_name = "LIB")]
        load: Vec<PathBuf>,
    },
    /// Show a task's tree.
    Tree {
        /// The task (or tree) file.
        file: PathBuf,
        /// As Graphviz DOT (pipe into `dot -Tpng`).
        #[arg(long)]
        dot: bool,
    },
    /// A real Franka: clear a reflex with automatic error recovery.
    Robot {
        /// What to do.
        #[command(subcommand)]
        action: RobotCommand,
    },
    /// The inference side of the paper's two-computer setup: serve a model's actions over UDP
    /// with the released code's protocol, for a robot computer running the `remote` policy
    /// backend (or the authors' robot side).
    ///
    /// Each datagram on --listen is one control tick's 18 current values as text `[v1, ...]`
    /// (`end` empties the history); once 7 are held, every batch of new observations gives one
    /// action from the latest and the 7th-latest (6 ticks back), sent to --reply as 34 bytes
    /// (4 x 127, counter, 24, six little-endian f32, 4 x 126). Prints actions served per second;
    /// Ctrl-C stops. Example:
    ///   tacdiff serve models/df3/model.safetensors --listen 0.0.0.0:1501 --reply 172.16.0.1:2333
    Serve {
        /// The model: a .safetensors file with its config beside it (native, onnx, torch), or a
        /// released .onnx graph (onnx).
        model: PathBuf,
        /// Where observations arrive, HOST:PORT (the released code's server port is 1501).
        #[arg(long, value_name = "HOST:PORT", default_value = "0.0.0.0:1501")]
        listen: String,
        /// Where actions go: the robot computer's HOST:PORT (the released code's robot port is
        /// 2333; the `remote` backend's `listen_on`).
        #[arg(long, value_name = "HOST:PORT")]
        reply: String,
        /// Policy backend: native, onnx or torch (any registered backend with a `model`
        /// parameter).
        #[arg(long, default_value = "native")]
        backend: String,
        /// Seed of the sampling noise.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// The simulated scene (MuJoCo): export it, or draw a trial.
    Sim {
        /// What to do.
        #[command(subcommand)]
        action: SimCommand,
    },
    /// Copy this binary and the native runtimes it uses into a folder that runs from anywhere.
    ///
    /// The build finds MuJoCo and libtorch in the checkout's `.runtime/` (an rpath), so the binary
    /// alone cannot be moved or installed. A bundle holds the binary, the non-system libraries it
    /// has loaded (MuJoCo, libtorch and what it links) and ONNX Runtime, and a launcher
    /// `DIR/bin/tacdiff` that runs it with those libraries; a missing one is named with the wheel
    /// it comes from. Files are hard-linked where DIR is on the same file system. About 1.2 GB.
    ///
    /// Example:
    ///   cargo run --release -- bundle --out ~/opt/tacdiff && ~/opt/tacdiff/bin/tacdiff run
    /// See doc/install.md.
    Bundle {
        /// The folder to write (must be empty or absent).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Replace an existing bundle in DIR.
        #[arg(long)]
        force: bool,
    },
    /// Reference of every primitive's parameters (units, defaults, ranges) and of the task and tree
    /// schema, generated from the code.
    Primitives {
        /// As JSON.
        #[arg(long)]
        json: bool,
        /// As Markdown (what doc/reference.md holds).
        #[arg(long)]
        markdown: bool,
    },
}

/// Options of `tacdiff train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// The LeRobot dataset (from `tacdiff collect`); repeat it to train on several at once
    /// (expert demonstrations and the policy-driven episodes of `collect --labels-from`).
    #[arg(long, value_name = "DIR", required = true)]
    pub data: Vec<PathBuf>,
    /// Width N of fc1..fc3: 128, 256, 512, 1024 are DF1..DF4 (any width >= 1 works).
    #[arg(long, default_value_t = 512)]
    pub neurons: usize,
    /// Output folder (created).
    #[arg(long, value_name = "MODEL_DIR")]
    pub out: PathBuf,
    /// Planned epochs (the cosine decay spans them).
    #[arg(long, default_value_t = 1500)]
    pub epochs: usize,
    /// Minibatch size.
    #[arg(long, default_value_t = 4096)]
    pub batch: usize,
    /// Initial learning rate (Adam).
    #[arg(long, default_value_t = 1e-3, value_parser = parse_lr)]
    pub lr: f64,
    /// Start from this model's weights (a model.safetensors with its model.json) instead of a
    /// fresh initialisation: fine-tuning, e.g. on demonstrations plus `collect --labels-from`
    /// episodes. Its normalisation statistics are kept; the layout flags (--neurons, --clock,
    /// --clock-max, --clock-knots, --pose, --no-internal-wrench, --normalise, --beta2) must describe it.
    #[arg(long, value_name = "MODEL")]
    pub init: Option<PathBuf>,
    /// Seed of the split, initialisation, batches and noise.
    #[arg(long, default_value_t = 42)]
    pub seed: u64,
    /// Wall-clock budget in seconds: the planned epochs shrink to fit (re-planned every epoch).
    #[arg(long, value_name = "SECONDS", value_parser = parse_budget)]
    pub budget: Option<f64>,
    /// Use at most this many samples (every k-th), for a short budget.
    #[arg(long)]
    pub max_samples: Option<usize>,
    /// Primitives whose ticks are not trained on (comma-separated): the policy replaces the
    /// insertion, so approach and contact are left out.
    #[arg(long, value_delimiter = ',', default_value = "approach,contact")]
    pub skip_primitives: Vec<String>,
    /// Keep only ticks in these phases (comma-separated; the dataset's `phase` column), for
    /// a policy that replaces part of a primitive, e.g. `wiggle,push` for
    /// trees/diffusion-aligned-insertion.yaml.
    #[arg(long, value_delimiter = ',')]
    pub phases: Vec<String>,
    /// Train on failed episodes too (default: successful ones only).
    #[arg(long)]
    pub include_failed: bool,
    /// Keep only the first SECONDS of each episode's trained ticks (from the hand-over): the
    /// part an expert's timed program covers. A policy stuck on the lip until the time limit
    /// (a `collect --labels-from` episode) otherwise adds seconds of the same state and label.
    #[arg(long, value_name = "SECONDS", value_parser = parse_window)]
    pub window_s: Option<f64>,
    /// The action column to learn: `feed_forward` (`action`, the expert's F_ff) or
    /// `equivalent` (`action.equivalent`, a_eq; datasets collected with
    /// `collect --equivalent-for`).
    #[arg(long, value_enum, default_value_t = ActionColumn::FeedForward)]
    pub action: ActionColumn,
    /// Normalise inputs and actions (off in the released code; statistics saved with the model).
    #[arg(long)]
    pub normalise: bool,
    /// Give the model the policy's clock (not in the paper): each observation gets a 19th value,
    /// the seconds since the hand-over (the episode's first trained tick), so that a skill that
    /// runs by time (the shipped corner-first expert) can be imitated. Runs on the native backend.
    #[arg(long)]
    pub clock: bool,
    /// With --clock: the clock input stops at this many seconds (in training and in use), so
    /// that past the demonstrations' timed part the model acts on what it observes alone and a
    /// long trial does not feed it clocks it never saw (the shipped expert's timed phases end
    /// after 3.9 s).
    #[arg(long, value_name = "SECONDS", requires = "clock")]
    pub clock_max: Option<f64>,
    /// With --clock-max: K hat features of the clock besides its value (K more values per
    /// observation): the weights with which the clock interpolates between K knots spread
    /// evenly over [0, clock-max] s (41 over 4 s: one every 0.1 s). Fed the clock as one value
    /// the network blurs the expert's sharp timed steps by about 0.25 s; over the knots its
    /// first layer can break anywhere on that grid.
    #[arg(long, value_name = "K", requires = "clock_max")]
    pub clock_knots: Option<usize>,
    /// Give the model the TCP pose in the nominal hole frame (not in the paper): 6 more values
    /// per observation, position [m] and rotation vector [rad], from the dataset's
    /// `observation.pose` (schema version 3). The spring of the policy's impedance depends on
    /// the pose, so an action expressed under it (`--action equivalent`) is a function of the
    /// pose. Runs on the native backend.
    #[arg(long)]
    pub pose: bool,
    /// Drop the internal wrench f_in, tau_in from each observation (6 values fewer). In
    /// simulation it is the previous tick's whole command, from which a model can copy its own
    /// last output (a loop of gain about 1 that runs away in closed loop). Runs on the native
    /// backend.
    #[arg(long)]
    pub no_internal_wrench: bool,
    /// Last beta of the schedule (released code 0.02; the paper's table 0.01).
    #[arg(long)]
    pub beta2: Option<f64>,
    /// libtorch threads (0: libtorch's choice, all cores). One is the default: on a 2-core
    /// machine shared with other work, two threads were 4x slower per step (spin-waiting).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
}

/// `tacdiff experiment` subcommands.
#[derive(Debug, Subcommand)]
pub enum ExperimentCommand {
    /// Join the output folders of shards of one config (refused when their config hashes
    /// differ) into DIR, and write its results.csv, report.md and plots.
    Merge {
        /// Shard output folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// The merged folder (created, or continued).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Delete what DIR holds first.
        #[arg(long)]
        restart: bool,
    },
}

/// `tacdiff robot` subcommands.
#[derive(Debug, Subcommand)]
pub enum RobotCommand {
    /// Automatic error recovery after a reflex (libfranka's automaticErrorRecovery): the robot
    /// can take a new motion afterwards. Some errors need recovery from Desk instead.
    ///
    ///   tacdiff robot recover --address 172.16.0.2
    ///
    /// The FCI takes one client at a time: with another connected (a running trial, Desk's
    /// apps) the robot never answers, and this gives up after --timeout-s with an error.
    Recover {
        /// The robot's FCI address: host or host:port.
        #[arg(long)]
        address: String,
        /// How long to wait for the robot's answer [s].
        #[arg(long, default_value_t = 5.0)]
        timeout_s: f64,
    },
}

/// `tacdiff sim` subcommands.
#[derive(Debug, Subcommand)]
pub enum SimCommand {
    /// Write the generated MJCF of a task's scene (arm at its start pose, hole at the nominal
    /// pose), loadable by MuJoCo's own tools.
    Export {
        /// A task with `driver: {plugin: mujoco}`.
        task: PathBuf,
        /// Output file.
        #[arg(short, long, default_value = "scene.xml")]
        out: PathBuf,
        /// The scene as trial SEED starts it (the hole perturbed, the arm at its start pose),
        /// for another simulator that cannot re-seed the hole (franka-sim); default: the
        /// nominal hole.
        #[arg(long)]
        seed: Option<u64>,
    },
    /// Run one trial and draw side views (x-z and y-z, in the hole frame) of its start and end.
    Snapshot {
        /// A task with an `object`.
        task: PathBuf,
        /// Seed (default: the task's).
        #[arg(long)]
        seed: Option<u64>,
        /// Output folder.
        #[arg(short, long, default_value = "out/snapshots")]
        out: PathBuf,
    },
}

/// `tacdiff dataset` subcommands.
#[derive(Debug, Subcommand)]
pub enum DatasetCommand {
    /// Draw one episode's insertion depth [mm] and 24 signals (external and internal wrench,
    /// twist, action) against time, primitive phases shaded, into a PNG.
    Plot {
        /// The dataset folder.
        dir: PathBuf,
        /// Episode number.
        #[arg(long)]
        episode: u64,
        /// Output PNG (default: episode-K.png).
        #[arg(short, long)]
        out: Option<PathBuf>,
    },
    /// Turn one episode into a Rerun recording (open it with `rerun FILE.rrd`).
    ///
    /// The recording holds the TCP's path in the hole frame, the external and internal wrench,
    /// the twist and the action (arrows and time series), the primitive and phase as a state
    /// time line; doc/rerun.md lists the entity paths. Example:
    ///   tacdiff dataset view out/cuboid-demos --episode 3 --rerun episode-3.rrd
    View {
        /// The dataset folder.
        dir: PathBuf,
        /// Episode number.
        #[arg(long)]
        episode: u64,
        /// Output .rrd file (default: episode-K.rrd).
        #[arg(long, value_name = "FILE.rrd", conflicts_with = "rerun_connect")]
        rerun: Option<PathBuf>,
        /// Send it to a running Rerun viewer instead: HOST:PORT or a rerun+http:// URL.
        #[arg(long, value_name = "ADDR")]
        rerun_connect: Option<String>,
    },
    /// Summarise a dataset: episodes, success rate, frames, files, size, features.
    Info {
        /// The dataset folder.
        dir: PathBuf,
        /// As JSON.
        #[arg(long)]
        json: bool,
        /// Also list every episode (seed, outcome, length).
        #[arg(long)]
        episodes: bool,
    },
}

/// `tacdiff trace` subcommands.
#[derive(Debug, Subcommand)]
pub enum TraceCommand {
    /// Draw one trial's trace into a PNG: insertion depth, external wrench, and the feed-forward
    /// wrench commanded against the policy's output, the active primitive shaded, the end reason
    /// in the title (read from the trial summary `tacdiff run` writes beside the trace,
    /// trace-seed-K.json). Example:
    ///   tacdiff run trees/tasks/cuboid-expert.yaml --trials 1 --trace out/traces
    ///   tacdiff trace plot out/traces/trace-seed-100000.csv -o trial.png
    Plot {
        /// The trace CSV (trace-seed-K.csv).
        trace: PathBuf,
        /// Output PNG (default: the trace's name with .png).
        #[arg(short, long)]
        out: Option<PathBuf>,
    },
}

/// `tacdiff bench` subcommands.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Full 50 (+8)-step actions per second for DF1..DF4 (random weights, the paper's sizes) and,
    /// where they are present, the authors' released ONNX graphs (TacDiffusion_model_128/256/512.onnx
    /// in the folder TACDIFF_RELEASED_ONNX names; not shipped), every variant side by side in one
    /// run: median and p10/p90.
    Inference {
        /// Seconds of timing per (model, variant), in (0, 3600].
        #[arg(long, default_value_t = 2.0, value_parser = parse_bench_seconds)]
        seconds: f64,
        /// All native variants (f32/f16/bf16/int8 on 1 and 2 threads), not just the exact ones.
        #[arg(long)]
        all_variants: bool,
        /// As JSON: a list of {model, neurons, backend, network_calls, actions_per_s_median, ...}.
        #[arg(long)]
        json: bool,
    },
}

/// `tacdiff model` subcommands.
#[derive(Debug, Subcommand)]
pub enum ModelCommand {
    /// Draw the denoising trace of one action: a_tau of every sampler call (T steps, then the
    /// extra ones at t = 1) for the six wrench components, from the same seeded noise.
    /// Example: tacdiff model plot-denoise models/df1/model.safetensors --obs 0,0,-5,... -o denoise.png
    PlotDenoise {
        /// The model file (.safetensors, or a released .onnx graph).
        model: PathBuf,
        /// 36 comma-separated values: the current observation, then the one 6 ticks back
        /// (default: a resting contact, F_ext z = -8 N, as in the insertion phase).
        #[arg(long, allow_hyphen_values = true)]
        obs: Option<String>,
        /// Number of sampled actions drawn (each its own line).
        #[arg(long, default_value_t = 5)]
        samples: usize,
        /// Seed of the sampling noise.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output PNG.
        #[arg(short, long, default_value = "denoise.png")]
        out: PathBuf,
    },
    /// Write a project model's weights with another element type, the config JSON beside it.
    /// f16 halves the file (each weight rounded to nearest; every backend reads it back as f32).
    /// Example: tacdiff model convert out/models/df4/model.safetensors --dtype f16 --out trees/models/df4/model.safetensors
    Convert {
        /// The model file (.safetensors with its config beside it).
        model: PathBuf,
        /// Element type of the written weights.
        #[arg(long, value_enum)]
        dtype: WeightDtypeArg,
        /// The file to write (its config JSON is written beside it); refused if it is MODEL.
        #[arg(long)]
        out: PathBuf,
    },
    /// Run K actions for one observation and print {"mean": [6], "std": [6], "backend": ...}.
    /// MODEL is a project model (.safetensors with its config beside it) or a released .onnx graph.
    Eval {
        /// The model file.
        model: PathBuf,
        /// 36 comma-separated values: the current observation, then the one 6 ticks back.
        #[arg(long, allow_hyphen_values = true)]
        obs: String,
        /// Number of sampled actions (1..=1000000).
        #[arg(long, default_value_t = 100, value_parser = parse_eval_samples)]
        samples: usize,
        /// Seed of the sampling noise.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Backend: native, onnx or torch.
        #[arg(long, default_value = "native")]
        backend: String,
        /// Print JSON (the only format).
        #[arg(long)]
        json: bool,
    },
}

/// The element type `tacdiff model convert` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum WeightDtypeArg {
    /// 32-bit floats (exact).
    F32,
    /// 16-bit IEEE half floats (half the size).
    F16,
}

/// Which action column of a dataset to learn or replay.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ActionColumn {
    /// `action`: the feed-forward wrench F_ff the expert commanded.
    #[value(name = "feed_forward")]
    FeedForward,
    /// `action.equivalent`: a_eq against the dataset's policy tree.
    Equivalent,
}

/// Six finite, non-negative disturbance amplitudes.
fn parse_amplitudes(s: &str) -> Result<[f64; 6], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>().map_err(|e| format!("`{}`: {e}", x.trim())))
        .collect::<Result<_, _>>()?;
    let a: [f64; 6] = v.try_into().map_err(|v: Vec<f64>| {
        format!("six amplitudes fx,fy,fz [N], tx,ty,tz [Nm] are needed, got {}", v.len())
    })?;
    if let Some(x) = a.iter().find(|x| !x.is_finite() || **x < 0.0) {
        return Err(format!("amplitude {x} must be finite and >= 0"));
    }
    Ok(a)
}

/// A positive, finite period in seconds.
fn parse_period(s: &str) -> Result<f64, String> {
    let p: f64 = s.parse().map_err(|e| format!("`{s}`: {e}"))?;
    if p.is_finite() && p > 0.0 { Ok(p) } else { Err(format!("{p} s: the period must be > 0")) }
}
