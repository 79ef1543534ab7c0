//! `tacdiff train`: the noise estimator trained (libtorch) on a recorded demonstration set,
//! written with its config, loss history and ONNX exports.

use anyhow::Context;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use plotters::prelude::*;
use std::io::Write;
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;
use tacdiff_diffusion_model::{ModelConfig, Schedule};
use tacdiff_policy_torch::{EpochRecord, TrainConfig, TrainingSet};
use tacdiff_recorder::{read_episode, read_summary};

use crate::cli::{ActionColumn, TrainArgs};

/// Ticks between the current and the previous observation: the executor's own, so that a model
/// learns the pairing it will be given.
const LAG: usize = tacdiff_core::observation::PREVIOUS_OFFSET;

/// Reads the episodes of every `--data` folder into one set of training samples.
fn load(args: &TrainArgs, layout: &ModelConfig) -> anyhow::Result<(TrainingSet, usize, usize)> {
    let mut set = TrainingSet::new(layout);
    let (mut episodes, mut frames) = (0usize, 0usize);
    for data in &args.data {
        let (e, f) = load_one(args, data, &mut set)?;
        episodes += e;
        frames += f;
    }
    Ok((set, episodes, frames))
}

/// Adds the episodes of the dataset `data` to `set`; returns the episodes and frames read.
fn load_one(args: &TrainArgs, data: &Path, set: &mut TrainingSet) -> anyhow::Result<(usize, usize)> {
    let summary = read_summary(data)?;
    if summary.episodes.is_empty() {
        return Err(anyhow::anyhow!("{}: the dataset has no episodes", data.display()));
    }
    if args.action == ActionColumn::Equivalent && summary.equivalent.is_none() {
        return Err(anyhow::anyhow!(
            "{}: --action equivalent, but the dataset has no `action.equivalent` column (schema version {}); \
             collect it with `tacdiff collect --equivalent-for TREE`",
            data.display(),
            summary.schema_version
        ));
    }
    let eps: Vec<u64> = summary
        .episodes
        .iter()
        .filter(|e| args.include_failed || e.success.unwrap_or(false))
        .map(|e| e.episode_index)
        .collect();
    if eps.is_empty() {
        return Err(anyhow::anyhow!(
            "{}: none of its {} episodes succeeded (--include-failed trains on them anyway)",
            data.display(),
            summary.episodes.len()
        ));
    }
    let bar = bar(eps.len() as u64, "reading episodes {pos}/{len} [{elapsed_precise}] {wide_bar} {msg}");
    if args.clock && summary.fps != 1000 {
        return Err(anyhow::anyhow!(
            "{}: --clock needs a 1 kHz dataset (the previous observation is 6 ms back), this one has {} fps",
            data.display(),
            summary.fps
        ));
    }
    if args.pose && summary.schema_version < 3 {
        return Err(anyhow::anyhow!(
            "{}: --pose needs the dataset's `observation.pose` column (schema version 3), this one is version {}; \
             collect it again with this tacdiff",
            data.display(),
            summary.schema_version
        ));
    }
    let mut frames = 0usize;
    for e in &eps {
        let f = read_episode(data, *e)?;
        frames += f.state.len();
        let mut keep: Vec<bool> = f
            .primitive
            .iter()
            .zip(&f.phase)
            .map(|(p, ph)| {
                !args.skip_primitives.iter().any(|s| s == p)
                    && (args.phases.is_empty() || args.phases.iter().any(|s| s == ph))
            })
            .collect();
        if let (Some(w), Some(first)) = (args.window_s, keep.iter().position(|k| *k)) {
            let last = first + (w * summary.fps as f64).round() as usize;
            keep.iter_mut().skip(last).for_each(|k| *k = false);
        }
        let actions = match args.action {
            ActionColumn::FeedForward => &f.action,
            ActionColumn::Equivalent => &f.equivalent,
        };
        if actions.len() != f.state.len() {
            return Err(anyhow::anyhow!(
                "{}: episode {e}: {} `{}` rows for {} frames",
                data.display(),
                actions.len(),
                action_column_name(args.action),
                f.state.len()
            ));
        }
        set.push_episode(&f.state, &f.pose, actions, &keep, LAG, summary.fps as f64)
            .map_err(|m| anyhow::anyhow!("{}: episode {e}: {m}", data.display()))?;
        bar.inc(1);
        bar.set_message(format!("{} samples", set.len()));
    }
    bar.finish_and_clear();
    Ok((eps.len(), frames))
}

/// The dataset column of an action choice.
fn action_column_name(a: ActionColumn) -> &'static str {
    match a {
        ActionColumn::FeedForward => tacdiff_recorder::schema::col::ACTION,
        ActionColumn::Equivalent => tacdiff_recorder::schema::col::ACTION_EQUIVALENT,
    }
}

fn bar(len: u64, template: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    bar.set_style(ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar()));
    if std::env::var_os("CI").is_some() {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar
}

/// `tacdiff train`.
pub fn run(args: &TrainArgs) -> anyhow::Result<ExitCode> {
    let mut model = ModelConfig::with_hidden(args.neurons);
    model.normalise = args.normalise;
    model.clock = args.clock;
    model.clock_max_s = args.clock_max;
    model.clock_knots = args.clock_knots.unwrap_or(0);
    model.pose = args.pose;
    model.internal_wrench = !args.no_internal_wrench;
    model.obs_dim = model.layout_obs_dim();
    if let Some(b2) = args.beta2 {
        model.beta2 = b2;
    }
    model.validate().map_err(|e| {
        anyhow::anyhow!(
            "the model configuration (--neurons {}, --clock, --clock-max, --clock-knots, --pose, --no-internal-wrench): {e}",
            args.neurons
        )
    })?;
    let init = match &args.init {
        None => None,
        Some(path) => {
            let m = tacdiff_diffusion_model::Model::load(path)
                .map_err(|e| anyhow::anyhow!("--init {}: {e}", path.display()))?;
            if m.config != model {
                return Err(anyhow::anyhow!(
                    "--init {}: its model.json describes another model than the flags do (width {}, clock {}, \
                     clock_max_s {:?}, clock_knots {}, pose {}, internal_wrench {}, normalise {}, beta2 {}; the flags: \
                     width {}, clock {}, clock_max_s {:?}, clock_knots {}, pose {}, internal_wrench {}, normalise {}, \
                     beta2 {})",
                    path.display(),
                    m.config.hidden,
                    m.config.clock,
                    m.config.clock_max_s,
                    m.config.clock_knots,
                    m.config.pose,
                    m.config.internal_wrench,
                    m.config.normalise,
                    m.config.beta2,
                    model.hidden,
                    model.clock,
                    model.clock_max_s,
                    model.clock_knots,
                    model.pose,
                    model.internal_wrench,
                    model.normalise,
                    model.beta2
                ));
            }
            Some(m)
        }
    };
    let cfg = TrainConfig {
        model,
        epochs: args.epochs,
        batch: args.batch,
        lr: args.lr,
        seed: args.seed,
        budget_s: args.budget,
        threads: args.threads,
        init,
        ..TrainConfig::default()
    };
    super::outputs::check_dir(&args.out, "--out")?;
    let t0 = Instant::now();
    let (mut set, episodes, frames) = load(args, &cfg.model)?;
    let all = set.len();
    if let Some(max) = args.max_samples
        && max > 0
        && all > max
    {
        set.thin(all.div_ceil(max));
    }
    eprintln!(
        "{} episodes, {frames} frames -> {all} samples (ticks outside {:?}{}, previous = {LAG} ticks back){}; read in {:.1} s",
        episodes,
        args.skip_primitives,
        if args.phases.is_empty() { String::new() } else { format!(", in phases {:?}", args.phases) },
        if set.len() < all { format!(", thinned to {}", set.len()) } else { String::new() },
        t0.elapsed().as_secs_f64()
    );
    std::fs::create_dir_all(&args.out).with_context(|| args.out.display().to_string())?;
    let pb = bar(1, "{spinner} epoch {msg} [{elapsed_precise}] {wide_bar} {pos}/{len} steps ({per_sec})");
    let csv_path = args.out.join("loss.csv");
    // Written as the epochs finish, so an interrupted run keeps its history.
    let mut csv = std::io::BufWriter::new(
        std::fs::File::create(&csv_path).with_context(|| csv_path.display().to_string())?,
    );
    let mut csv_err: Option<std::io::Error> = None;
    if let Err(e) = writeln!(csv, "epoch,steps,lr,train_loss,val_loss,wall_s") {
        csv_err = Some(e);
    }
    let outcome = tacdiff_policy_torch::train(
        &cfg,
        &set,
        |p| {
            pb.set_length((p.epochs * p.steps_per_epoch) as u64);
            pb.set_position(p.step as u64);
            let val = p.val_loss.map_or(String::from("-"), |v| format!("{v:.4}"));
            pb.set_message(format!("{}/{} loss {:.4} val {val}", p.epoch, p.epochs, p.loss));
        },
        |r: &EpochRecord| {
            let val = r.val_loss.map_or(String::new(), |v| format!("{v:.6}"));
            let line = writeln!(
                csv,
                "{},{},{:.6e},{:.6},{val},{:.2}",
                r.epoch, r.steps, r.lr, r.train_loss, r.wall_s
            )
            .and_then(|()| csv.flush());
            if let Err(e) = line {
                csv_err.get_or_insert(e);
            }
            if r.val_loss.is_some() {
                let line = format!(
                    "epoch {:>5}  steps {:>7}  lr {:.2e}  train {:.5}  val {val}  ({:.0} s)",
                    r.epoch, r.steps, r.lr, r.train_loss, r.wall_s
                );
                // A hidden bar (not a terminal, or CI) swallows println: logs still get the line.
                if pb.is_hidden() { eprintln!("{line}") } else { pb.println(line) }
            }
        },
    )?;
    pb.finish_and_clear();
    drop(csv);
    if let Some(e) = csv_err {
        return Err(anyhow::anyhow!("{}: {e}", csv_path.display()));
    }

    let weights = args.out.join("model.safetensors");
    outcome.model.save(&weights)?;
    let step = args.out.join("model-step.onnx");
    let sampler = args.out.join("model.onnx");
    tacdiff_diffusion_model::export::export_step(&outcome.model, &step)?;
    tacdiff_diffusion_model::export::export_sampler(&outcome.model, &Schedule::new(&cfg.model), &sampler)?;
    let png = args.out.join("loss.png");
    plot_losses(&outcome.history, args.neurons, &png)?;
    let last = outcome.history.last();
    let first_val = outcome.history.iter().find_map(|r| r.val_loss);
    let last_val = outcome.history.iter().rev().find_map(|r| r.val_loss);
    let command: Vec<String> = std::env::args().skip(1).collect();
    let summary = serde_json::json!({
        "command": format!("tacdiff {}", command.join(" ")),
        "data": if args.data.len() == 1 { serde_json::json!(args.data[0].display().to_string()) } else { serde_json::json!(args.data.iter().map(|d| d.display().to_string()).collect::<Vec<_>>()) }, "episodes": episodes, "frames": frames,
        "skip_primitives": args.skip_primitives, "phases": args.phases, "window_s": args.window_s,
        "samples": all, "samples_used": set.len(), "train_samples": outcome.split.0, "val_samples": outcome.split.1,
        "neurons": args.neurons, "parameters": cfg.model.parameter_count(),
        "epochs_planned": args.epochs, "epochs_run": outcome.history.len(), "steps": last.map_or(0, |r| r.steps),
        "batch": args.batch, "lr": args.lr, "init": args.init.as_ref().map(|p| p.display().to_string()), "seed": args.seed, "budget_s": args.budget,
        "normalise": args.normalise, "clock": args.clock, "clock_max_s": args.clock_max, "clock_knots": args.clock_knots, "pose": args.pose, "internal_wrench": !args.no_internal_wrench, "beta2": cfg.model.beta2, "action": action_column_name(args.action),
        "first_val_loss": first_val, "last_val_loss": last_val, "last_train_loss": last.map(|r| r.train_loss),
        "wall_s": t0.elapsed().as_secs_f64(),
    });
    let summary_path = args.out.join("train.json");
    let summary = super::vocab::document(summary);
    std::fs::write(&summary_path, serde_json::to_string_pretty(&summary)?)
        .with_context(|| summary_path.display().to_string())?;
    println!(
        "trained DF(N={}) on {} samples ({} train / {} val): {} epochs, {} steps, validation loss {} -> {}, {:.1} s",
        args.neurons,
        set.len(),
        outcome.split.0,
        outcome.split.1,
        outcome.history.len(),
        last.map_or(0, |r| r.steps),
        first_val.map_or("-".into(), |v| format!("{v:.5}")),
        last_val.map_or("-".into(), |v| format!("{v:.5}")),
        t0.elapsed().as_secs_f64()
    );
    for p in [
        &weights,
        &tacdiff_diffusion_model::config_path(&weights),
        &sampler,
        &step,
        &csv_path,
        &png,
        &summary_path,
    ] {
        println!("  {}", p.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// Training and validation loss against epoch, log scale.
fn plot_losses(history: &[EpochRecord], neurons: usize, png: &Path) -> anyhow::Result<()> {
    tacdiff_recorder::register_font()?;
    let err = |e: &dyn std::fmt::Display| anyhow::anyhow!("{}: {e}", png.display());
    let root = BitMapBackend::new(png, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let losses: Vec<f64> = history
        .iter()
        .flat_map(|r| [Some(r.train_loss), r.val_loss])
        .flatten()
        .filter(|v| *v > 0.0)
        .collect();
    let lo = losses.iter().copied().fold(f64::INFINITY, f64::min).max(1e-12);
    let hi = losses.iter().copied().fold(0.0f64, f64::max).max(lo * 1.01);
    let epochs = history.len().max(2);
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("DDPM noise-estimation loss, N = {neurons}"), ("sans-serif", 24))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(1f64..epochs as f64, (lo * 0.9..hi * 1.1).log_scale())
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc("epoch")
        .y_desc("MSE of the predicted noise")
        .y_labels(15)
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.3}"))
        .label_style(("sans-serif", 16))
        .draw()
        .map_err(|e| err(&e))?;
    let blue = RGBColor(31, 119, 180);
    let orange = RGBColor(255, 127, 14);
    chart
        .draw_series(LineSeries::new(
            history.iter().map(|r| (r.epoch as f64, r.train_loss)),
            blue.stroke_width(2),
        ))
        .map_err(|e| err(&e))?
        .label("training (mean over the epoch)")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], blue.stroke_width(2)));
    let val: Vec<(f64, f64)> =
        history.iter().filter_map(|r| r.val_loss.map(|v| (r.epoch as f64, v))).collect();
    chart
        .draw_series(LineSeries::new(val.iter().copied(), orange.stroke_width(2)))
        .map_err(|e| err(&e))?
        .label("validation (fixed t and noise)")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], orange.stroke_width(2)));
    chart.draw_series(val.iter().map(|p| Circle::new(*p, 4, orange.filled()))).map_err(|e| err(&e))?;
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .draw()
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
