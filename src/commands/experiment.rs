//! `tacdiff experiment` and `tacdiff experiment merge`.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use tacdiff_evaluation::{EvalError, Grid, Shard, load_config, outputs as grid_outputs, run as eval};

pub struct ExperimentArgs {
    pub config: Option<PathBuf>,
    pub out: Option<PathBuf>,
    pub jobs: usize,
    pub shard: Option<String>,
    pub restart: bool,
}

/// Invalid input prints its `FILE:LINE:COL` lines and exits 2; the rest is an error message.
fn fail(e: EvalError) -> anyhow::Result<ExitCode> {
    match e {
        EvalError::Invalid(d) => Ok(super::report(&d)),
        other => Err(other.into()),
    }
}

fn bar(len: u64) -> ProgressBar {
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} trials {pos}/{len} [{elapsed_precise}] {wide_bar} {per_sec} ETA {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    // CI logs are files: no bar there.
    bar.set_draw_target(if std::env::var_os("CI").is_some() {
        ProgressDrawTarget::hidden()
    } else {
        ProgressDrawTarget::stderr()
    });
    bar
}

fn outputs(dir: &Path, meta: &tacdiff_evaluation::Meta) -> anyhow::Result<()> {
    grid_outputs::write_outputs(dir, meta)?;
    println!("wrote {0}/results.csv and {0}/report.md", dir.display());
    Ok(())
}

pub fn run(args: ExperimentArgs) -> anyhow::Result<ExitCode> {
    let (Some(config), Some(out)) = (args.config, args.out) else {
        return Err(anyhow::anyhow!("give the config file and --out DIR"));
    };
    let shard = match args.shard.as_deref().map(Shard::parse).transpose() {
        Ok(s) => s.unwrap_or(Shard::ALL),
        Err(e) => return fail(e),
    };
    super::outputs::check_dir(&out, "--out")?;
    let cfg = match load_config(&config) {
        Ok(c) => c,
        Err(e) => return fail(e),
    };
    let (mut registry, errors) = crate::registry::registry();
    for e in errors {
        tracing::warn!("{e}");
    }
    let grid = match Grid::build(&cfg, &mut registry) {
        Ok(g) => g,
        Err(e) => return fail(e),
    };
    let bar = bar(0);
    let on_progress = |p: &eval::Progress| {
        bar.set_length(p.to_do as u64);
        bar.set_position(p.done as u64);
        bar.set_message(format!("{:.0} % success", 100.0 * p.successes as f64 / p.done.max(1) as f64));
    };
    let options = eval::RunOptions { jobs: args.jobs, shard, restart: args.restart };
    let registry_factory = || crate::registry::registry().0;
    let result = eval::run_experiment(&cfg, &grid, &out, &options, &registry_factory, &on_progress);
    bar.finish_and_clear();
    let s = match result {
        Ok(s) => s,
        Err(e) => return fail(e),
    };
    // Shard 0 (or the whole grid) also traces one trial for the filter's figure.
    if shard.index == 0
        && let Err(e) = tacdiff_evaluation::filter_trial::record(&grid, &out, &registry_factory)
    {
        eprintln!("warning: the filter figure's trial: {e}");
    }
    for p in &s.removed {
        eprintln!("removed {}: left by an interrupted run (that trial runs again)", p.display());
    }
    println!(
        "experiment {}: config hash {}, {} cells, shard {}/{}: {} of the grid's {} trial runs, {} already stored, {} run now in {:.1} s",
        cfg.name(),
        grid.hash,
        grid.cells.len(),
        shard.index,
        shard.count,
        s.shard_units,
        s.grid_units,
        s.skipped,
        s.ran,
        s.wall_s
    );
    outputs(&out, &eval::meta_for(&cfg, &grid))?;
    for e in &s.errors {
        eprintln!("error: {e}");
    }
    Ok(if s.errors.is_empty() { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

pub fn merge(dirs: &[PathBuf], out: &Path, restart: bool) -> anyhow::Result<ExitCode> {
    super::outputs::check_dir(out, "--out")?;
    let meta = eval::merge(dirs, out, restart)?;
    println!("merged {} folders of config {} into {}", dirs.len(), meta.config_hash, out.display());
    outputs(out, &meta)?;
    Ok(ExitCode::SUCCESS)
}
