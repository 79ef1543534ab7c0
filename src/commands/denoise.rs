//! `tacdiff model plot-denoise`: how a_tau moves from noise to the action over the sampler's
//! calls (the paper's denoising figure), one panel per wrench component.

use plotters::prelude::*;
use std::path::Path;
use std::process::ExitCode;
use tacdiff_diffusion_model::Schedule;
use tacdiff_diffusion_model::noise::{fill_standard_normal, noise_rng};

const NAMES: [&str; 6] = ["F_x [N]", "F_y [N]", "F_z [N]", "tau_x [Nm]", "tau_y [Nm]", "tau_z [Nm]"];

/// Parses 36 comma-separated values, or gives the default resting contact.
fn observation(obs: Option<&str>) -> anyhow::Result<Vec<f32>> {
    let Some(text) = obs else {
        // Pushing on the lip: F_ext z = -8 N now and 6 ticks ago, nothing else.
        let mut x = vec![0.0f32; 36];
        x[2] = -8.0;
        x[20] = -8.0;
        return Ok(x);
    };
    let x: Vec<f32> = text
        .split(',')
        .map(|v| v.trim().parse::<f32>().map_err(|_| anyhow::anyhow!("--obs: `{v}` is not a number")))
        .collect::<Result<_, _>>()?;
    if x.len() != 36 {
        return Err(anyhow::anyhow!(
            "--obs needs 36 values (current then previous observation), got {}",
            x.len()
        ));
    }
    Ok(x)
}

/// `tacdiff model plot-denoise`.
pub fn plot_denoise(
    model: &Path,
    obs: Option<&str>,
    samples: usize,
    seed: u64,
    out: &Path,
) -> anyhow::Result<ExitCode> {
    if samples == 0 || samples > 50 {
        return Err(anyhow::anyhow!("--samples {samples}: draw 1 to 50"));
    }
    let x = observation(obs)?;
    super::outputs::check_file(out, "-o")?;
    let m = super::model::load_model(model)?;
    let schedule = Schedule::new(&m.config);
    let calls = schedule.calls();
    let mut rng = noise_rng(seed);
    let mut traces = Vec::with_capacity(samples);
    for _ in 0..samples {
        let mut noise = vec![0.0f32; m.config.noise_len()];
        fill_standard_normal(&mut rng, &mut noise);
        let mut trace = vec![noise[..m.config.action_dim].to_vec()];
        m.sample(&schedule, &x, &noise, Some(&mut trace))?;
        traces.push(trace);
    }
    tacdiff_recorder::register_font()?;
    let err = |e: &dyn std::fmt::Display| anyhow::anyhow!("{}: {e}", out.display());
    let root = BitMapBackend::new(out, (1500, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let title = format!(
        "denoising of {samples} actions: {} (N = {}), {} steps + {} at t = 1, seed {seed}",
        model.file_name().map_or_else(String::new, |f| f.to_string_lossy().into_owned()),
        m.config.hidden,
        m.config.steps,
        m.config.extra_steps
    );
    let (top, body) = root.split_vertically(50);
    top.draw(&Text::new(title, (20, 15), ("sans-serif", 22))).map_err(|e| err(&e))?;
    let palette = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
    ];
    for (j, panel) in body.split_evenly((2, 3)).iter().enumerate() {
        let vals = traces.iter().flat_map(|t| t.iter().map(move |a| a[j] as f64));
        let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
        let pad = ((hi - lo) * 0.05).max(1e-3);
        let mut chart = ChartBuilder::on(panel)
            .caption(NAMES[j], ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(55)
            .build_cartesian_2d(0f64..calls as f64, (lo - pad)..(hi + pad))
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("sampler call (0 = initial noise; grey: extra calls at t = 1)")
            .x_label_formatter(&|v| format!("{v:.0}"))
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(|e| err(&e))?;
        // The extra calls at t = 1, z = 0.
        let t_end = m.config.steps as f64;
        chart
            .draw_series([Rectangle::new(
                [(t_end, lo - pad), (calls as f64, hi + pad)],
                RGBColor(200, 200, 200).mix(0.4).filled(),
            )])
            .map_err(|e| err(&e))?;
        for (k, t) in traces.iter().enumerate() {
            let c = palette[k % palette.len()];
            chart
                .draw_series(LineSeries::new(
                    t.iter().enumerate().map(|(i, a)| (i as f64, a[j] as f64)),
                    c.stroke_width(2),
                ))
                .map_err(|e| err(&e))?;
        }
    }
    root.present().map_err(|e| err(&e))?;
    let finals: Vec<String> = traces
        .iter()
        .filter_map(|t| t.last())
        .map(|a| format!("[{}]", a.iter().map(|v| format!("{v:.3}")).collect::<Vec<_>>().join(", ")))
        .collect();
    println!("{}", out.display());
    for f in finals {
        println!("  action {f}");
    }
    Ok(ExitCode::SUCCESS)
}
