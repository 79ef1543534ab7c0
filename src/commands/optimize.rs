//! `tacdiff optimize`: CMA-ES over the expert's parameters (crate tacdiff-experiment): the 18
//! search parameters of an `expert_insert` tree, or the 12 of the shipped `corner_insert` one.

use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::process::ExitCode;
use tacdiff_experiment::{Settings, Space, optimise, values_yaml};

pub struct OptimizeArgs {
    pub task: PathBuf,
    pub set: Vec<String>,
    pub generations: usize,
    pub population: usize,
    pub seeds: usize,
    pub base_seed: u64,
    pub jobs: usize,
    pub sigma: f64,
    pub out: Option<PathBuf>,
}

pub fn run(args: OptimizeArgs) -> anyhow::Result<ExitCode> {
    let (task, registry) = match super::load_task_with(&args.task, &args.set)? {
        Ok(t) => t,
        Err(code) => return Ok(code),
    };
    let space = Space::for_task(&task)?;
    eprintln!(
        "optimising {} parameters of `{}`: {}",
        space.dims.len(),
        space.primitive,
        space.dims.iter().map(dimension_name).collect::<Vec<_>>().join(", ")
    );
    let settings = Settings {
        generations: args.generations,
        population: args.population,
        seeds: args.seeds,
        base_seed: args.base_seed,
        jobs: args.jobs,
        sigma: args.sigma,
        optimiser_seed: 1,
    };
    if let Some(p) = &args.out {
        super::outputs::check_file(p, "--out")?;
        let stem = p.file_stem().map_or_else(|| "tuned".into(), |s| s.to_string_lossy().into_owned());
        super::outputs::check_file(&p.with_file_name(format!("{stem}.tree.yaml")), "--out (its tree)")?;
    }
    let total = (settings.generations * settings.population) as u64;
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} candidates {pos}/{len} [{elapsed_precise}] {wide_bar} eta {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let libs: Vec<PathBuf> =
        task.spec.plugins.iter().map(|l| tacdiff_core::tree::load::relative(&task.path, l)).collect();
    // A library that loaded when the task was checked but fails now is reported; the
    // evaluation that needed it then fails and stops the optimisation.
    let load_errors = std::sync::Mutex::new(Vec::<String>::new());
    let make_registry = || {
        let mut r = crate::registry::registry().0;
        for l in &libs {
            if let Err(e) = r.load(l)
                && let Ok(mut errors) = load_errors.lock()
            {
                errors.push(format!("plugin library {}: {e}", l.display()));
            }
        }
        r
    };
    let on_eval = || bar.inc(1);
    let mut on_gen = |p: &tacdiff_experiment::Progress| {
        let line = format!(
            "generation {:>3}: best cost {:.4} ({}/{} successes), generation mean {:.4}",
            p.generation, p.best_cost, p.best_successes, p.trials, p.generation_mean
        );
        if bar.is_hidden() {
            eprintln!("{line}");
        } else {
            bar.println(line);
        }
        bar.set_message(format!("best {:.3}", p.best_cost));
    };
    let outcome = optimise(&task, &space, &settings, &make_registry, &on_eval, &mut on_gen);
    let load_errors = load_errors.into_inner().unwrap_or_else(|p| p.into_inner());
    let outcome = outcome.map_err(|e| {
        let mut lines = load_errors.clone();
        lines.dedup();
        lines.push(e.to_string());
        anyhow::Error::msg(lines.join("\nerror: "))
    })?;
    bar.finish_and_clear();
    let yaml = values_yaml(&task, &space, &outcome.values)?;
    println!(
        "start: cost {:.4} ({}/{} successes); best: cost {:.4} ({}/{} successes)",
        outcome.start.cost,
        outcome.start.successes,
        outcome.start.trials,
        outcome.evaluation.cost,
        outcome.evaluation.successes,
        outcome.evaluation.trials
    );
    let header = format!(
        "# tacdiff optimize {}: best of {} generations x {} candidates, {} seeds each from {}; cost {:.4}, {}/{} successes\n",
        args.task.display(),
        outcome.history.len(),
        settings.population,
        settings.seeds,
        settings.base_seed,
        outcome.evaluation.cost,
        outcome.evaluation.successes,
        outcome.evaluation.trials
    );
    match &args.out {
        Some(p) => {
            let tuned: serde_yaml::Mapping = serde_yaml::from_str(&yaml)?;
            let w = super::tuned::write(&task, &registry, &space.primitive, &tuned, p, &header)?;
            println!(
                "wrote the task {} and its tree {} (`{}` tuned); run it with: tacdiff run {}",
                w.task.display(),
                w.tree.display(),
                space.primitive,
                w.task.display()
            );
        }
        None => print!(
            "{header}# the `{}` action's parameters in {}:\n{yaml}",
            space.primitive,
            args.task.display()
        ),
    }
    Ok(ExitCode::SUCCESS)
}

/// A dimension as the tree names it: `tilt_time_s`, `search_amplitude[0]`, `search_stiffness[0,1]`.
fn dimension_name(d: &tacdiff_experiment::Dimension) -> String {
    if d.indices.is_empty() {
        d.param.clone()
    } else {
        let i: Vec<String> = d.indices.iter().map(usize::to_string).collect();
        format!("{}[{}]", d.param, i.join(","))
    }
}
