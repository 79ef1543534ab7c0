//! `tacdiff sim`: the simulated scene of a task as MJCF, and pictures of a trial.

use super::report;
use anyhow::Context;
use std::path::Path;
use std::process::ExitCode;
use tacdiff_core::task::load_task;
use tacdiff_driver_mujoco::{ObjectSpec, export_scene, export_scene_seeded, side_view_png};

/// Writes the generated MJCF of a MuJoCo task.
pub fn export(task: &Path, out: &Path, seed: Option<u64>) -> anyhow::Result<ExitCode> {
    super::outputs::check_file(out, "-o")?;
    let (mut registry, _) = crate::registry::registry();
    let t = match load_task(task, &[], &mut registry) {
        Ok(t) => t,
        Err(d) => return Ok(report(&d)),
    };
    if t.spec.driver.plugin != "mujoco" {
        return Err(anyhow::anyhow!(
            "{}: `sim export` needs a task with `driver: {{plugin: mujoco}}`",
            task.display()
        ));
    }
    let object = t
        .object_file
        .as_ref()
        .ok_or_else(|| anyhow::anyhow!("{}: the task names no `object`", task.display()))?;
    let (xml, start_q) = match seed {
        Some(s) => {
            let (xml, q) = export_scene_seeded(object, &t.hole, &t.driver_params, s)?;
            (xml, Some(q))
        }
        None => (export_scene(object, &t.hole, &t.driver_params)?, None),
    };
    std::fs::write(out, xml).with_context(|| out.display().to_string())?;
    println!(
        "wrote {} (load it with MuJoCo: python -m mujoco.viewer --mjcf={})",
        out.display(),
        out.display()
    );
    if let (Some(s), Some(q)) = (seed, start_q) {
        // The start configuration of that trial, in the form `--set driver.params.start_q=` takes.
        let q: Vec<String> = q.iter().map(|v| format!("{v:.9}")).collect();
        println!("seed {s}: start_q [{}]", q.join(", "));
    }
    Ok(ExitCode::SUCCESS)
}

/// Runs one trial and draws side views of its start and end.
pub fn snapshot(task: &Path, seed: Option<u64>, dir: &Path) -> anyhow::Result<ExitCode> {
    super::outputs::check_dir(dir, "-o")?;
    let (mut registry, _) = crate::registry::registry();
    let t = match load_task(task, &[], &mut registry) {
        Ok(t) => t,
        Err(d) => return Ok(report(&d)),
    };
    let object_file = t
        .object_file
        .as_ref()
        .ok_or_else(|| anyhow::anyhow!("{}: the task names no `object`", task.display()))?;
    let object = ObjectSpec::from_file(object_file)?;
    let mut exec = t.build_executor(&registry, false)?;
    let seed = seed.unwrap_or(t.spec.seed);
    let out = exec.run_trial(seed)?;
    std::fs::create_dir_all(dir).with_context(|| dir.display().to_string())?;
    // The one font of every plot; the snapshot draws with it.
    tacdiff_recorder::register_font()?;
    // Only the end knows how the trial went.
    let verdict = if out.success { "success" } else { "failure" };
    let titles = [
        ("start", out.start_pose, format!("{} seed {seed}, start (t = 0.00 s)", object.name)),
        (
            "end",
            out.end_pose,
            format!("{} seed {seed}, end (t = {:.2} s, {verdict})", object.name, out.time_s),
        ),
    ];
    for (name, pose, title) in titles {
        let path = dir.join(format!("seed-{seed}-{name}.png"));
        let local = out.judged_hole.inverse() * pose;
        side_view_png(&object, &local, &path, &title)?;
        println!("wrote {}: {title}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}
