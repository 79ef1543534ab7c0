//! `tacdiff collect`: expert demonstrations into a LeRobot v3.0 dataset.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::process::ExitCode;
use tacdiff_recorder::{CollectOptions, Progress, collect};

pub struct CollectArgs {
    pub task: PathBuf,
    pub episodes: u64,
    pub out: PathBuf,
    pub jobs: usize,
    pub set: Vec<String>,
    pub restart: bool,
    pub equivalent_for: Option<PathBuf>,
    pub labels_from: Option<PathBuf>,
    pub disturbance: Option<tacdiff_core::executor::DisturbanceSpec>,
}

/// Bytes in words (MB = 10^6 bytes).
pub fn size_text(bytes: u64) -> String {
    let b = bytes as f64;
    if b >= 1e9 {
        format!("{:.2} GB", b / 1e9)
    } else if b >= 1e6 {
        format!("{:.1} MB", b / 1e6)
    } else {
        format!("{:.1} kB", b / 1e3)
    }
}

pub fn run(args: CollectArgs) -> anyhow::Result<ExitCode> {
    let (task, registry) = match super::load_task_with(&args.task, &args.set)? {
        Ok(t) => t,
        Err(code) => return Ok(code),
    };
    let equivalent = match &args.equivalent_for {
        None => None,
        Some(tree) => Some(
            tacdiff_recorder::equivalent_reference(tree, &registry, &task.spec.vars)
                .map_err(|e| anyhow::anyhow!("--equivalent-for: {e}"))?,
        ),
    };
    if let Some(e) = &equivalent {
        eprintln!(
            "recording action.equivalent for {} ({}: stiffness {:?}, damping {:?})",
            e.spec.policy_tree,
            e.primitive,
            e.spec.stiffness,
            e.spec.damping.map(|d| (d * 1e6).round() / 1e6)
        );
    }
    let label_tree = match &args.labels_from {
        None => None,
        Some(tree) => Some(
            tacdiff_recorder::label_tree(tree, &registry, &task.spec.vars)
                .map_err(|e| anyhow::anyhow!("--labels-from: {e}"))?,
        ),
    };
    if let Some(l) = &label_tree {
        eprintln!(
            "the task's tree drives; action.equivalent labels the command of {} ticked beside it",
            l.path.display()
        );
    }
    if let Some(d) = &args.disturbance {
        if let Some(unknown) = d.skip.iter().find(|n| registry.primitive(n).is_none()) {
            return Err(anyhow::anyhow!(
                "--disturb-skip: no primitive `{unknown}` (known: {})",
                registry.names(tacdiff_core::plugin::PluginKind::Primitive).join(", ")
            ));
        }
        if equivalent.is_none() {
            eprintln!(
                "warning: --disturb without --equivalent-for: the recorded `action` column holds the \
                 primitive's feed-forward only, not the disturbance, so no column labels what was sent"
            );
        }
        eprintln!(
            "disturbing the executed command by up to {:?} (N, Nm; TCP frame), new target every {} s, \
             except in {:?}",
            d.amplitude, d.period_s, d.skip
        );
    }
    super::outputs::check_dir(&args.out, "--out")?;
    if args.restart {
        let removed = tacdiff_recorder::remove_dataset(&args.out)?;
        if removed > 0 {
            eprintln!(
                "--restart: deleted the dataset in {} ({removed} files: data, metadata and staged episodes)",
                args.out.display()
            );
        }
    }
    let options = CollectOptions {
        episodes: args.episodes,
        jobs: args.jobs.max(1),
        equivalent,
        disturbance: args.disturbance,
        label_tree,
        ..Default::default()
    };
    let bar = ProgressBar::new(args.episodes);
    bar.set_style(
        ProgressStyle::with_template("{spinner} episodes {pos}/{len} [{elapsed_precise}] {wide_bar} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_draw_target(ProgressDrawTarget::stderr());
    bar.set_message("starting");
    let mut on_progress = |p: &Progress| {
        bar.set_length(p.target);
        bar.set_position(p.stored);
        bar.set_message(format!(
            "{:.2} episodes/s, {}/{} succeeded ({:.0} %)",
            p.episodes_per_s,
            p.successes,
            p.stored,
            100.0 * p.success_rate()
        ));
        ControlFlow::Continue(())
    };
    let result = collect(&task, || crate::registry::registry().0, &args.out, &options, &mut on_progress);
    bar.finish_and_clear();
    let s = result?;
    let t = &s.totals;
    for p in &s.resume.removed {
        eprintln!(
            "removed {}: a partial or out-of-sequence file of an interrupted run (recorded again)",
            p.display()
        );
    }
    if s.resume.from_data_files + s.resume.from_staging > 0 {
        println!(
            "resumed: {} episodes were already stored ({} recovered from an interrupted run)",
            s.resume.from_data_files + s.resume.from_staging,
            s.resume.from_staging
        );
    }
    println!(
        "dataset {}: {} episodes ({} recorded now), {} succeeded ({:.1} %), {} frames at 1 kHz",
        s.out_dir.display(),
        t.episodes,
        s.recorded,
        t.successes,
        if t.episodes == 0 { 0.0 } else { 100.0 * t.successes as f64 / t.episodes as f64 },
        t.frames
    );
    println!(
        "wall {:.2} s for {:.2} s of robot time ({:.1}x real time, {:.2} episodes/s)",
        s.wall_s,
        s.robot_s,
        if s.wall_s > 0.0 { s.robot_s / s.wall_s } else { 0.0 },
        if s.wall_s > 0.0 { s.recorded as f64 / s.wall_s } else { 0.0 }
    );
    println!("size {} ({} bytes)", size_text(t.bytes), t.bytes);
    Ok(ExitCode::SUCCESS)
}
