//! One module per subcommand.

mod bundle;
mod collect;
mod dataset;
mod dataset_view;
mod denoise;
mod experiment;
mod model;
mod optimize;
mod outputs;
mod plugins;
mod reference;
mod rerun;
mod robot;
mod run;
mod serve;
mod sim;
mod trace_csv;
mod trace_plot;
mod train;
mod tree;
mod tuned;
mod validate;
mod vocab;

use crate::cli::Command;
use std::process::ExitCode;
use tacdiff_core::diag::Diagnostics;

/// Exit status for invalid input files.
pub const EXIT_INVALID: u8 = 2;

/// Prints diagnostics one per line and returns the invalid-input status.
pub fn report(d: &Diagnostics) -> ExitCode {
    for line in &d.0 {
        eprintln!("{line}");
    }
    ExitCode::from(EXIT_INVALID)
}

/// Loads a task with `--set` overrides and the registry it was checked against. `Err(code)`
/// carries the exit status after the diagnostics were printed.
pub fn load_task_with(
    task: &std::path::Path,
    set: &[String],
) -> anyhow::Result<Result<(tacdiff_core::task::LoadedTask, tacdiff_core::plugin::Registry), ExitCode>> {
    let overrides: Vec<tacdiff_core::task::Override> =
        set.iter().map(|s| tacdiff_core::task::Override::parse(s)).collect::<Result<_, _>>()?;
    let (mut registry, errors) = crate::registry::registry();
    for e in errors {
        tracing::warn!("{e}");
    }
    Ok(match tacdiff_core::task::load_task(task, &overrides, &mut registry) {
        Ok(t) => {
            let libs: Vec<String> = t
                .spec
                .plugins
                .iter()
                .map(|l| tacdiff_core::tree::load::relative(&t.path, l).display().to_string())
                .collect();
            for e in registry.entries().iter().filter(|e| libs.contains(&e.source)) {
                tracing::info!(
                    "loaded {} plugin `{}` (API {}) from {} (the task's `plugins:`)",
                    e.kind.as_str(),
                    e.name,
                    e.api_version,
                    e.source
                );
            }
            for w in &t.warnings {
                tracing::warn!("{w}");
            }
            Ok((t, registry))
        }
        Err(d) => Err(report(&d)),
    })
}

/// Runs a subcommand; its error names the file, line and field where one is at fault.
pub fn dispatch(cmd: Command) -> anyhow::Result<ExitCode> {
    match cmd {
        Command::Validate { files, load_plugins } => Ok(validate::run(&files, load_plugins)),
        Command::Run { task, trials, seed, set, jobs, trace, json, rerun, rerun_connect, min_success } => {
            let rerun = rerun::Sink::from_flags(rerun, rerun_connect);
            run::run(run::RunArgs { task, trials, seed, set, jobs, trace, json, rerun, min_success })
        }
        Command::Optimize { task, set, generations, population, seeds, base_seed, jobs, sigma, out } => {
            optimize::run(optimize::OptimizeArgs {
                task,
                set,
                generations,
                population,
                seeds,
                base_seed,
                jobs,
                sigma,
                out,
            })
        }
        Command::Collect {
            task,
            episodes,
            out,
            jobs,
            mut set,
            seed,
            restart,
            equivalent_for,
            labels_from,
            disturb,
            disturb_period,
            disturb_skip,
        } => {
            // Demonstrations stay below the evaluation seeds the task files name.
            match seed {
                Some(s) => set.push(format!("seed={s}")),
                None if !set.iter().any(|s| s.trim_start().starts_with("seed=")) => set.push("seed=0".into()),
                None => {}
            }
            let disturbance = disturb.map(|amplitude| tacdiff_core::executor::DisturbanceSpec {
                amplitude,
                period_s: disturb_period,
                skip: disturb_skip,
            });
            collect::run(collect::CollectArgs {
                task,
                episodes,
                out,
                jobs,
                set,
                restart,
                equivalent_for,
                labels_from,
                disturbance,
            })
        }
        Command::Experiment { action, config, out, jobs, shard, restart } => match action {
            Some(crate::cli::ExperimentCommand::Merge { dirs, out, restart }) => {
                experiment::merge(&dirs, &out, restart)
            }
            None => experiment::run(experiment::ExperimentArgs { config, out, jobs, shard, restart }),
        },
        Command::Train(args) => train::run(&args),
        Command::Dataset { action } => match action {
            crate::cli::DatasetCommand::Plot { dir, episode, out } => {
                dataset::plot(&dir, episode, out.as_deref())
            }
            crate::cli::DatasetCommand::Info { dir, json, episodes } => dataset::info(&dir, json, episodes),
            crate::cli::DatasetCommand::View { dir, episode, rerun: file, rerun_connect } => {
                let sink = rerun::Sink::from_flags(file, rerun_connect)
                    .unwrap_or_else(|| rerun::Sink::File(format!("episode-{episode}.rrd").into()));
                dataset_view::view(&dir, episode, &sink)
            }
        },
        Command::Trace { action } => match action {
            crate::cli::TraceCommand::Plot { trace, out } => trace_plot::run(&trace, out.as_deref()),
        },
        Command::Bench { what } => match what {
            crate::cli::BenchCommand::Inference { seconds, all_variants, json } => {
                model::bench_inference(seconds, json, all_variants)
            }
        },
        Command::Model { action } => match action {
            crate::cli::ModelCommand::Eval { model: m, obs, samples, seed, backend, json: _ } => {
                model::eval(&m, &obs, samples, seed, &backend)
            }
            crate::cli::ModelCommand::Convert { model: m, dtype, out } => model::convert(&m, dtype, &out),
            crate::cli::ModelCommand::PlotDenoise { model: m, obs, samples, seed, out } => {
                denoise::plot_denoise(&m, obs.as_deref(), samples, seed, &out)
            }
        },
        Command::Bundle { out, force } => bundle::run(&out, force),
        Command::Plugins { json, load } => plugins::run(json, &load),
        Command::Tree { file, dot } => Ok(tree::run(&file, dot)),
        Command::Primitives { json, markdown } => reference::run(json, markdown),
        Command::Robot { action } => match action {
            crate::cli::RobotCommand::Recover { address, timeout_s } => robot::recover(&address, timeout_s),
        },
        Command::Serve { model, listen, reply, backend, seed } => {
            serve::run(&model, &listen, &reply, &backend, seed)
        }
        Command::Sim { action } => match action {
            crate::cli::SimCommand::Export { task, out, seed } => sim::export(&task, &out, seed),
            crate::cli::SimCommand::Snapshot { task, seed, out } => sim::snapshot(&task, seed, &out),
        },
    }
}
