//! `tacdiff run`.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::Write;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};
use tacdiff_core::driver::LinkReport;
use tacdiff_core::executor::{Executor, Trace, TrialOutcome};
use tacdiff_core::plugin::Registry;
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
        ",depth_m,x_m,y_m,z_m,hole_x_m,hole_y_m,hole_z_m,hole_rx_rad,hole_ry_rad,hole_rz_rad,primitive,phase"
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
        for v in &r.hole_pose {
            write!(f, ",{v:.6e}")?;
        }
        writeln!(f, ",{},{}", trace.label(r), trace.phase_label(r))?;
    }
    Ok(path)
}

struct Collected {
    outcomes: Vec<TrialOutcome>,
    errors: Vec<String>,
}

/// Collects `tacdiff run`'s trials: writes each trace, counts successes for the bar.
struct RunSink<'a> {
    seeds: &'a [u64],
    trace_dir: Option<&'a Path>,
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
    fn prepare(&self, exec: &mut Executor, _registry: &Registry) -> Result<(), String> {
        exec.set_stop_request(self.stop.clone());
        Ok(())
    }

    fn finished(&self, job: usize, o: TrialOutcome, exec: &Executor) -> ControlFlow<()> {
        let seed = self.seeds.get(job).copied().unwrap_or(o.seed);
        if let Some(dir) = self.trace_dir {
            if let Err(e) = write_trace(dir, seed, exec.trace()) {
                lock(&self.collected).errors.push(format!("trace of seed {seed}: {e}"));
            }
            if let Some(csv) = exec.driver().recent_states_csv()
                && let Err(e) = write_recent_states(dir, seed, &csv)
            {
                lock(&self.collected).errors.push(format!("robot states of seed {seed}: {e}"));
            }
        }
        if o.success {
            self.successes.fetch_add(1, Ordering::Relaxed);
        }
        lock(&self.collected).outcomes.push(o);
        self.tick();
        if self.stop.is_requested() { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
    }

    fn failed(&self, e: TrialError) -> ControlFlow<()> {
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
    bar: &ProgressBar,
    stop: StopRequest,
) -> Result<Collected, String> {
    let sink = RunSink {
        seeds,
        trace_dir,
        bar,
        collected: Mutex::new(Collected { outcomes: Vec::new(), errors: Vec::new() }),
        successes: AtomicUsize::new(0),
        stop,
    };
    let trial_jobs: Vec<TrialJob> = seeds.iter().map(|&s| TrialJob::plain(0, s)).collect();
    let registry = || crate::registry::registry().0;
    tacdiff_core::runner::run_trials(&[task], &registry, &trial_jobs, jobs, trace_dir.is_some(), &sink)
        .map_err(|e| e.to_string())?;
    let mut c = sink.collected.into_inner().unwrap_or_else(|p| p.into_inner());
    c.outcomes.sort_by_key(|o| o.seed);
    Ok(c)
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

pub fn run(args: RunArgs) -> Result<ExitCode, String> {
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
        let r = run_trials(&task, &seeds, args.jobs, trace_dir.as_deref(), &bar, stop.clone());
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
    Ok(code)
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
) -> Result<ExitCode, String> {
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
        let results: Vec<_> = c
            .outcomes
            .iter()
            .map(|o| serde_json::json!({"seed": o.seed, "success": o.success, "reason": o.reason, "time_s": o.time_s, "depth_m": o.depth_m, "goal_error": o.goal_error, "policy_inferences": o.inferences, "reason_text": o.reason.to_string(), "end": o.end_text(), "ended_in": o.context, "peaks": o.peaks, "damping_capped_ticks": o.damping_capped_ticks, "link": o.link}))
            .collect();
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
            "results": results,
        });
        println!("{}", serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?);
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
        for e in &c.errors {
            eprintln!("error: {e}");
        }
    }
    Ok(if c.errors.is_empty() { ExitCode::SUCCESS } else { ExitCode::from(1) })
}
