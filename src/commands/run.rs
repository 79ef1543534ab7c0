//! `tacdiff run`.

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::Write;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};
use tacdiff_core::driver::LinkReport;
use tacdiff_core::executor::{EndReason, Executor, Trace, TrialOutcome};
use tacdiff_core::plugin::{PluginError, Registry};
use tacdiff_core::runner::{TrialError, TrialJob, TrialSink};
use tacdiff_core::stop::StopRequest;
use tacdiff_core::task::LoadedTask;
use tacdiff_core::timing::TickTimer;
use tacdiff_recorder::schema::OBSERVATION_NAMES;

pub struct RunArgs {
    pub task: PathBuf,
    pub trials: Option<u32>,
    pub seed: Option<u64>,
    pub set: Vec<String>,
    pub jobs: usize,
    pub trace: Option<PathBuf>,
    pub json: bool,
    pub rerun: Option<super::rerun::Sink>,
    pub min_success: Option<f64>,
}

/// One trial in the JSON vocabulary ([`super::vocab`]): a `results` entry of `run --json`, and
/// the trial summary written beside its trace.
fn trial_json(o: &TrialOutcome) -> serde_json::Value {
    serde_json::json!({
        "seed": o.seed, "success": o.success, "reason": super::vocab::reason(&o.reason), "time_s": o.time_s,
        "depth_m": o.depth_m, "goal_error": o.goal_error, "policy_inferences": o.inferences, "end": o.end_text(),
        "ended_in": o.context, "peaks": o.peaks, "damping_capped_ticks": o.damping_capped_ticks, "link": o.link,
    })
}

/// `trace-seed-K.json` beside the trace: the trial's summary, for `tacdiff trace plot`.
fn write_summary(csv: &Path, o: &TrialOutcome) -> std::io::Result<()> {
    let v = super::vocab::document(trial_json(o));
    std::fs::write(csv.with_extension("json"), serde_json::to_string_pretty(&v)?)
}

/// The run's stop flag, which SIGINT (Ctrl-C) and SIGTERM set.
static STOP: OnceLock<StopRequest> = OnceLock::new();

#[cfg(unix)]
extern "C" fn on_signal(_: libc::c_int) {
    if let Some(s) = STOP.get() {
        s.request();
    }
    // A second Ctrl-C ends the process at once (a robot then stops on the lost link).
    // SAFETY: signal(2) is async-signal-safe; SIG_DFL is a valid disposition.
    unsafe {
        libc::signal(libc::SIGINT, libc::SIG_DFL);
    }
}

/// Ctrl-C stops the trial in progress through the executor's defined stop (hold the pose, ramp
/// the feed-forward out; the trial ends as `fault: stopped on request`) and runs no more.
fn install_stop_handler() -> StopRequest {
    let stop = STOP.get_or_init(StopRequest::new).clone();
    stop.clear();
    #[cfg(unix)]
    // SAFETY: `on_signal` only reads a set OnceLock, stores to an atomic and calls signal(2),
    // all async-signal-safe; it is a valid `extern "C" fn(c_int)`.
    unsafe {
        let handler = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
        libc::signal(libc::SIGINT, handler);
        libc::signal(libc::SIGTERM, handler);
    }
    stop
}

/// The robot's last states (a real robot driver's ring buffer) beside the trace.
fn write_recent_states(dir: &Path, seed: u64, csv: &str) -> std::io::Result<PathBuf> {
    let path = dir.join(format!("trace-seed-{seed}.robot.csv"));
    std::fs::write(&path, csv)?;
    Ok(path)
}

fn write_trace(dir: &Path, seed: u64, trace: &Trace) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    let path = dir.join(format!("trace-seed-{seed}.csv"));
    let mut f = std::io::BufWriter::new(std::fs::File::create(&path)?);
    write!(f, "time_s")?;
    for n in OBSERVATION_NAMES {
        write!(f, ",{n}")?;
    }
    for n in [
        "ff_fx", "ff_fy", "ff_fz", "ff_tx", "ff_ty", "ff_tz", "df_fx", "df_fy", "df_fz", "df_tx", "df_ty",
        "df_tz", "cmd_fx", "cmd_fy", "cmd_fz", "cmd_tx", "cmd_ty", "cmd_tz",
    ] {
        write!(f, ",{n}")?;
    }
    // The pose in the nominal hole frame (what a policy trained with --pose takes) after the
    // base-frame position.
    writeln!(
        f,
        ",depth_m,x_m,y_m,z_m,hole_x_m,hole_y_m,hole_z_m,hole_rx_rad,hole_ry_rad,hole_rz_rad,\
         k_x_n_per_m,k_y_n_per_m,k_z_n_per_m,k_rx_nm_per_rad,k_ry_nm_per_rad,k_rz_nm_per_rad,primitive,phase"
    )?;
    for r in &trace.rows {
        write!(f, "{:.4}", r.time_s)?;
        for v in r.observation.iter().chain(&r.feed_forward).chain(&r.policy_output).chain(&r.wrench) {
            write!(f, ",{v:.6e}")?;
        }
        write!(
            f,
            ",{:.6e},{:.6e},{:.6e},{:.6e}",
            r.depth_m, r.position_m[0], r.position_m[1], r.position_m[2]
        )?;
        for v in r.hole_pose.iter().chain(&r.stiffness) {
            write!(f, ",{v:.6e}")?;
        }
        writeln!(f, ",{},{}", trace.label(r), trace.phase_label(r))?;
    }
    Ok(path)
}

/// After a trial (never during it): its end at info level (`-v`), the tree's leaf and phase
/// changes at debug level (`-vv`).
fn log_trial(o: &TrialOutcome, exec: &Executor) {
    tracing::info!(
        "seed {}: trial ended, {} at {:.3} s: {}",
        o.seed,
        if o.success { "success" } else { "failure" },
        o.time_s,
        o.end_text()
    );
    if tracing::enabled!(tracing::Level::DEBUG) {
        let t = exec.transitions();
        for r in t.rows() {
            let phase = if r.phase.is_empty() { String::new() } else { format!(" (phase {})", r.phase) };
            tracing::debug!("seed {}: {:8.3} s  node {}{phase}", o.seed, r.time_s, exec.leaf_label(r.leaf));
        }
        if t.dropped() > 0 {
            tracing::debug!("seed {}: {} more transitions not kept", o.seed, t.dropped());
        }
    }
}

struct Collected {
    outcomes: Vec<TrialOutcome>,
    errors: Vec<String>,
    recordings: Vec<String>,
}

/// What `--rerun` / `--rerun-connect` needs for each trial's recording.
struct RerunJob<'a> {
    python: PathBuf,
    sink: super::rerun::Sink,
    task: &'a LoadedTask,
    object: Option<serde_json::Value>,
    stamp: String,
}

impl RerunJob<'_> {
    fn record(&self, seed: u64, o: &TrialOutcome, exec: &Executor, several: bool) -> anyhow::Result<String> {
        let scratch = super::rerun::Scratch::new(&seed.to_string())?;
        let trace = exec.trace();
        let csv = write_trace(&scratch.0, seed, trace).with_context(|| scratch.0.display().to_string())?;
        let offset = self.task.hole.inverse() * o.judged_hole;
        let (t, r) = (offset.translation.vector, offset.rotation.scaled_axis());
        let name = self.task.spec.name.clone().unwrap_or_else(|| self.task.path.display().to_string());
        let status = |s: Option<tacdiff_core::primitive::Status>| match s {
            None => serde_json::Value::Null,
            Some(tacdiff_core::primitive::Status::Running) => "running".into(),
            Some(tacdiff_core::primitive::Status::Success) => "success".into(),
            Some(tacdiff_core::primitive::Status::Failure) => "failure".into(),
        };
        let statuses: Vec<_> = trace
            .statuses
            .iter()
            .map(|c| serde_json::json!({"row": c.row, "node": c.node, "status": status(c.status)}))
            .collect();
        let summary = format!(
            "# {name}, seed {seed}\n\n{} after {:.3} s, depth {:.2} mm: {}\n\n\
             {} ticks; {} rows and {} node status changes did not fit the trace.\n",
            if o.success { "Success" } else { "Failure" },
            o.time_s,
            o.depth_m * 1e3,
            o.end_text(),
            trace.rows.len(),
            trace.dropped,
            trace.statuses_dropped,
        );
        let meta = serde_json::json!({
            "recording_id": format!("{name}-seed-{seed}-{}", self.stamp),
            "name": format!("{name}, seed {seed}"),
            "object": self.object,
            "hole_offset": [t.x, t.y, t.z, r.x, r.y, r.z],
            "nodes": trace.node_labels,
            "statuses": statuses,
            "summary": summary,
        });
        super::rerun::convert(&self.python, &csv, &meta, &self.sink.for_seed(seed, several), &scratch)
    }
}

/// Collects `tacdiff run`'s trials: writes each trace, counts successes for the bar.
struct RunSink<'a> {
    seeds: &'a [u64],
    trace_dir: Option<&'a Path>,
    rerun: Option<&'a RerunJob<'a>>,
    bar: &'a ProgressBar,
    collected: Mutex<Collected>,
    successes: AtomicUsize,
    stop: StopRequest,
}

impl RunSink<'_> {
    fn tick(&self) {
        self.bar.inc(1);
        let done = self.bar.position().max(1);
        self.bar.set_message(format!(
            "{:.0} % success",
            100.0 * self.successes.load(Ordering::Relaxed) as f64 / done as f64
        ));
    }
}

impl TrialSink for RunSink<'_> {
    fn prepare(&self, exec: &mut Executor, _registry: &Registry) -> Result<(), PluginError> {
        exec.set_stop_request(self.stop.clone());
        Ok(())
    }

    fn finished(&self, job: usize, o: TrialOutcome, exec: &Executor) -> ControlFlow<()> {
        let seed = self.seeds.get(job).copied().unwrap_or(o.seed);
        if let Some(dir) = self.trace_dir {
            if let Err(e) = write_trace(dir, seed, exec.trace()).and_then(|csv| write_summary(&csv, &o)) {
                lock(&self.collected).errors.push(format!("trace of seed {seed}: {e}"));
            }
            if let Some(csv) = exec.driver().recent_states_csv()
                && let Err(e) = write_recent_states(dir, seed, &csv)
            {
                lock(&self.collected).errors.push(format!("robot states of seed {seed}: {e}"));
            }
        }
        if let Some(job) = self.rerun {
            match job.record(seed, &o, exec, self.seeds.len() > 1) {
                Ok(line) => lock(&self.collected).recordings.push(line),
                Err(e) => lock(&self.collected).errors.push(format!("seed {seed}: {e}")),
            }
        }
        log_trial(&o, exec);
        if o.success {
            self.successes.fetch_add(1, Ordering::Relaxed);
        }
        lock(&self.collected).outcomes.push(o);
        self.tick();
        if self.stop.is_requested() { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
    }

    fn failed(&self, e: TrialError) -> ControlFlow<()> {
        tracing::warn!("seed {}: trial could not run: {}", e.seed, e.message);
        lock(&self.collected).errors.push(format!("seed {}: {}", e.seed, e.message));
        self.tick();
        if self.stop.is_requested() { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
    }
}

fn run_trials(
    task: &LoadedTask,
    seeds: &[u64],
    jobs: usize,
    trace_dir: Option<&Path>,
    rerun: Option<&RerunJob<'_>>,
    bar: &ProgressBar,
    stop: StopRequest,
) -> anyhow::Result<Collected> {
    let sink = RunSink {
        seeds,
        trace_dir,
        rerun,
        bar,
        collected: Mutex::new(Collected { outcomes: Vec::new(), errors: Vec::new(), recordings: Vec::new() }),
        successes: AtomicUsize::new(0),
        stop,
    };
    let trial_jobs: Vec<TrialJob> = seeds.iter().map(|&s| TrialJob::plain(0, s)).collect();
    let registry = || crate::registry::registry().0;
    let record_trace = trace_dir.is_some() || rerun.is_some();
    tacdiff_core::runner::run_trials(&[task], &registry, &trial_jobs, jobs, record_trace, &sink)?;
    let mut c = sink.collected.into_inner().unwrap_or_else(|p| p.into_inner());
    c.outcomes.sort_by_key(|o| o.seed);
    Ok(c)
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

pub fn run(args: RunArgs) -> anyhow::Result<ExitCode> {
    let (task, _registry) = match super::load_task_with(&args.task, &args.set)? {
        Ok(t) => t,
        Err(code) => return Ok(code),
    };
    let trials = args.trials.unwrap_or(task.spec.trials).max(1);
    let base = args.seed.unwrap_or(task.spec.seed);
    let seeds: Vec<u64> = (0..trials as u64).map(|k| base + k).collect();
    let trace_dir = args.trace.clone().or_else(|| {
        task.spec.record.trace.then(|| {
            task.spec.record.out.as_ref().map_or_else(
                || PathBuf::from("out/traces"),
                |o| tacdiff_core::tree::load::relative(&task.path, o),
            )
        })
    });
    if let Some(d) = &trace_dir {
        super::outputs::check_dir(d, if args.trace.is_some() { "--trace" } else { "record.out" })?;
    }
    let rerun = match &args.rerun {
        None => None,
        Some(sink) => {
            if let super::rerun::Sink::File(p) = sink {
                super::outputs::check_file(p, "--rerun")?;
            }
            let object = match &task.object_file {
                None => None,
                Some(f) => Some(super::rerun::object_json(&tacdiff_driver_mujoco::ObjectSpec::from_file(f)?)),
            };
            Some(RerunJob {
                python: super::rerun::find_python()?,
                sink: sink.clone(),
                task: &task,
                object,
                stamp: super::rerun::run_stamp(),
            })
        }
    };
    let bar = ProgressBar::new(trials as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} trials {pos}/{len} [{elapsed_precise}] {wide_bar} {per_sec} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    // Only draw for runs long enough to be worth watching.
    bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    let started = Instant::now();
    let stop = install_stop_handler();
    let show = std::thread::scope(|s| {
        let b = bar.clone();
        let watcher = s.spawn(move || {
            std::thread::sleep(Duration::from_secs(1));
            if !b.is_finished() {
                b.set_draw_target(indicatif::ProgressDrawTarget::stderr());
            }
        });
        let r =
            run_trials(&task, &seeds, args.jobs, trace_dir.as_deref(), rerun.as_ref(), &bar, stop.clone());
        bar.finish_and_clear();
        let _ = watcher.join();
        r
    });
    let collected = show?;
    let wall = started.elapsed().as_secs_f64();
    let code = summarise(&task, &collected, wall, args.json, trace_dir.as_deref())?;
    if stop.is_requested() {
        eprintln!("stopped on request after {} of {trials} trials", collected.outcomes.len());
        // 128 + SIGINT, as a shell reports a process Ctrl-C ended.
        return Ok(ExitCode::from(130));
    }
    Ok(verdict(&collected, trials as usize, args.min_success).map_or(code, |message| {
        eprintln!("error: {message}");
        ExitCode::from(1)
    }))
}

/// Why the run as a whole failed, past the trials' own errors: no trial ran (each could not
/// start or ended in an error), or the success rate over all requested trials is below
/// `--min-success`.
fn verdict(c: &Collected, requested: usize, min_success: Option<f64>) -> Option<String> {
    let errored = c.outcomes.iter().filter(|o| matches!(o.reason, EndReason::Error(_))).count();
    if requested > 0 && c.errors.len() + errored >= requested {
        let first = c.errors.first().cloned().or_else(|| {
            c.outcomes
                .iter()
                .find(|o| matches!(o.reason, EndReason::Error(_)))
                .map(|o| format!("seed {}: {}", o.seed, o.reason))
        });
        return Some(format!(
            "no trial ran: all {requested} ended in an error{}",
            first.map_or(String::new(), |f| format!(" (first: {f})"))
        ));
    }
    let floor = min_success?;
    let ok = c.outcomes.iter().filter(|o| o.success).count();
    let rate = ok as f64 / requested.max(1) as f64;
    (rate < floor).then(|| {
        format!("success rate {rate:.3} ({ok} of {requested} trials) is below --min-success {floor}")
    })
}

/// The link figures of all trials that have them, merged.
fn merged_link(c: &Collected) -> Option<LinkReport> {
    let mut it = c.outcomes.iter().filter_map(|o| o.link);
    let mut total = it.next()?;
    for l in it {
        total.merge(&l);
    }
    Some(total)
}

fn summarise(
    task: &LoadedTask,
    c: &Collected,
    wall_s: f64,
    json: bool,
    trace_dir: Option<&Path>,
) -> anyhow::Result<ExitCode> {
    let n = c.outcomes.len();
    let ok: Vec<&TrialOutcome> = c.outcomes.iter().filter(|o| o.success).collect();
    let rate = if n == 0 { 0.0 } else { ok.len() as f64 / n as f64 };
    let mean_time =
        if ok.is_empty() { f64::NAN } else { ok.iter().map(|o| o.time_s).sum::<f64>() / ok.len() as f64 };
    let mut timer = TickTimer::new(1_000_000);
    for o in &c.outcomes {
        timer.merge(&o.timer);
    }
    let sim_s: f64 = c.outcomes.iter().map(|o| o.time_s).sum();
    let name = task.spec.name.clone().unwrap_or_else(|| task.path.display().to_string());
    if json {
        let results: Vec<_> = c.outcomes.iter().map(trial_json).collect();
        let mut peaks = tacdiff_core::safety::Peaks::default();
        for o in &c.outcomes {
            peaks.merge(&o.peaks);
        }
        let v = serde_json::json!({
            "task": name,
            "peaks": peaks,
            "safety_stops": c.outcomes.iter().filter(|o| o.reason.is_safety_stop()).count(),
            "trials": n,
            "successes": ok.len(),
            "success_rate": rate,
            "mean_time_s": if mean_time.is_finite() { serde_json::json!(mean_time) } else { serde_json::Value::Null },
            "efficiency": if mean_time.is_finite() { serde_json::json!(rate / mean_time) } else { serde_json::Value::Null },
            "wall_s": wall_s,
            "real_time_factor": if wall_s > 0.0 { sim_s / wall_s } else { 0.0 },
            "tick_compute_ns": {"median": timer.quantile_ns(0.5), "p99": timer.quantile_ns(0.99), "max": timer.max_ns(), "overruns": timer.overruns(), "ticks": timer.count()},
            "link": merged_link(c),
            "errors": c.errors,
            "recordings": c.recordings,
            "results": results,
        });
        super::vocab::print(v)?;
    } else {
        println!("task {name}: {} / {n} succeeded ({:.1} %)", ok.len(), 100.0 * rate);
        if mean_time.is_finite() {
            println!(
                "mean time of successful trials {mean_time:.3} s, efficiency {:.3} /s",
                rate / mean_time
            );
        }
        for o in &c.outcomes {
            println!(
                "  seed {:>6}  {:<8} {:>7.3} s  depth {:>7.2} mm  {}",
                o.seed,
                if o.success { "success" } else { "failure" },
                o.time_s,
                o.depth_m * 1e3,
                o.end_text()
            );
            if let Some(l) = o.link {
                println!("                link: {l}");
            }
        }
        if let Some(l) = merged_link(c) {
            println!("robot link, all trials: {l}");
        }
        println!(
            "tick compute (driver excluded): median {} ns, p99 {} ns, max {} ns, {} overruns of 1 ms in {} ticks",
            timer.quantile_ns(0.5),
            timer.quantile_ns(0.99),
            timer.max_ns(),
            timer.overruns(),
            timer.count()
        );
        println!(
            "wall {wall_s:.2} s for {sim_s:.2} s of robot time ({:.1}x real time)",
            if wall_s > 0.0 { sim_s / wall_s } else { 0.0 }
        );
        if let Some(d) = trace_dir {
            println!("traces in {}", d.display());
        }
        for r in &c.recordings {
            println!("recording {r}");
        }
        for e in &c.errors {
            eprintln!("error: {e}");
        }
    }
    Ok(if c.errors.is_empty() { ExitCode::SUCCESS } else { ExitCode::from(1) })
}
