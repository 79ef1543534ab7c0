//! The report's PNGs (plotters, the recorder's embedded font): execution-time box plot,
//! efficiency per policy and object, filter-ablation bars, success against the inference rate.
//! A plot without data (no ablation in the config) is not drawn, and the report says so.

use crate::error::EvalError;
use crate::paper;
use crate::report::{ReportRow, ablation_pairs, objects, rate_series, report_rows};
use crate::stats::Stats;
use crate::store::{Meta, Row};
use plotters::prelude::*;
use std::path::{Path, PathBuf};

type Plot = Result<(), Box<dyn std::error::Error>>;

fn plot_err(path: &Path) -> impl FnOnce(Box<dyn std::error::Error>) -> EvalError + '_ {
    move |e| EvalError::Plot { path: path.to_path_buf(), message: e.to_string() }
}

/// A category axis label: the name at whole numbers, nothing between.
fn category(names: &[String], v: f64) -> String {
    let i = v.round();
    if (v - i).abs() > 1e-6 || i < 0.0 {
        return String::new();
    }
    names.get(i as usize).cloned().unwrap_or_default()
}

fn boxplot(path: &Path, cats: &[(String, Stats)]) -> Plot {
    // Horizontal boxes: the category names read along the y axis.
    let height = (120 + 34 * cats.len() as u32).max(360);
    let root = BitMapBackend::new(path, (900, height)).into_drawing_area();
    root.fill(&WHITE)?;
    // Top to bottom in the report's order.
    let names: Vec<String> = cats.iter().rev().map(|(n, _)| n.clone()).collect();
    let xmax = cats.iter().flat_map(|(_, s)| s.times_s.last().copied()).fold(1.0, f64::max) * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption("Execution time of successful trials", ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(50)
        .y_label_area_size(300)
        .build_cartesian_2d(0.0..xmax, -0.5..(cats.len() as f64 - 0.5))?;
    chart
        .configure_mesh()
        .disable_y_mesh()
        .y_labels(2 * cats.len() + 1)
        .y_label_formatter(&|v| category(&names, *v))
        .x_desc("time [s]")
        .draw()?;
    for (i, (_, s)) in cats.iter().enumerate() {
        if s.times_s.is_empty() {
            continue;
        }
        let y = (cats.len() - 1 - i) as f64;
        let c = Palette99::pick(i).to_rgba();
        let (q1, q2, q3) = (s.time_quantile(0.25), s.time_quantile(0.5), s.time_quantile(0.75));
        let (lo, hi) = (s.times_s[0], s.times_s[s.times_s.len() - 1]);
        chart.draw_series(std::iter::once(Rectangle::new(
            [(q1, y - 0.3), (q3, y + 0.3)],
            c.mix(0.4).filled(),
        )))?;
        chart.draw_series(std::iter::once(Rectangle::new(
            [(q1, y - 0.3), (q3, y + 0.3)],
            c.stroke_width(1),
        )))?;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(q2, y - 0.3), (q2, y + 0.3)],
            BLACK.stroke_width(2),
        )))?;
        chart.draw_series(std::iter::once(PathElement::new(vec![(lo, y), (q1, y)], BLACK)))?;
        chart.draw_series(std::iter::once(PathElement::new(vec![(q3, y), (hi, y)], BLACK)))?;
    }
    root.present()?;
    Ok(())
}

/// Grouped bars: one group per category, one bar per series; values in `v[series][category]`.
fn grouped_bars(
    path: &Path,
    title: &str,
    y_desc: &str,
    groups: &[String],
    series: &[(String, Vec<f64>)],
) -> Plot {
    let per_group = (30 * series.len().max(1) as u32).max(180);
    let width = (160 + per_group * groups.len() as u32).max(720);
    let root = BitMapBackend::new(path, (width, 540)).into_drawing_area();
    root.fill(&WHITE)?;
    let ymax =
        series.iter().flat_map(|(_, v)| v.iter().copied()).filter(|x| x.is_finite()).fold(0.0, f64::max);
    let ymax = if ymax > 0.0 { ymax * 1.25 } else { 1.0 };
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(-0.5..(groups.len() as f64 - 0.5), 0.0..ymax)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(2 * groups.len() + 1)
        .x_label_formatter(&|v| category(groups, *v))
        .y_desc(y_desc)
        .draw()?;
    let n = series.len().max(1) as f64;
    let w = 0.8 / n;
    for (k, (name, vals)) in series.iter().enumerate() {
        let c = Palette99::pick(k).to_rgba();
        let x0 = -0.4 + w * k as f64;
        chart
            .draw_series(vals.iter().enumerate().filter(|(_, v)| v.is_finite()).map(move |(g, v)| {
                let x = g as f64 + x0;
                Rectangle::new([(x, 0.0), (x + w * 0.9, *v)], c.filled())
            }))?
            .label(name.clone())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], c.filled()));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

fn rate_plot(path: &Path, series: &[(String, Vec<(f64, Stats)>)]) -> Plot {
    let root = BitMapBackend::new(path, (800, 520)).into_drawing_area();
    root.fill(&WHITE)?;
    let xmax = series.iter().flat_map(|(_, p)| p.iter().map(|(r, _)| *r)).fold(1.0, f64::max) * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption("Success against the inference rate", ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(50)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..xmax, 0.0..105.0)?;
    chart.configure_mesh().x_desc("inference rate [Hz]").y_desc("success [%]").draw()?;
    for (k, (name, pts)) in series.iter().enumerate() {
        let c = Palette99::pick(k).to_rgba();
        let line: Vec<(f64, f64)> = pts.iter().map(|(r, s)| (*r, 100.0 * s.rate())).collect();
        chart
            .draw_series(LineSeries::new(line.clone(), c.stroke_width(2)))?
            .label(name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(2)));
        chart.draw_series(line.into_iter().map(|p| Circle::new(p, 4, c.filled())))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

fn filter_plot(path: &Path, ticks: &[crate::filter_trial::Tick]) -> Plot {
    let root = BitMapBackend::new(path, (900, 760)).into_drawing_area();
    root.fill(&WHITE)?;
    let (title, body) = root.split_vertically(40);
    title.titled(
        "The filter on one trial: raw policy output and the filtered 1 kHz feed-forward",
        ("sans-serif", 18),
    )?;
    let t0 = ticks.first().map_or(0.0, |t| t.0);
    let t1 = ticks.last().map_or(1.0, |t| t.0).max(t0 + 1e-3);
    for (panel, (axis, name)) in
        body.split_evenly((3, 1)).iter().zip([(0, "fx [N]"), (1, "fy [N]"), (2, "fz [N]")])
    {
        let (lo, hi) = ticks
            .iter()
            .flat_map(|(_, r, f)| [r[axis], f[axis]])
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        let (lo, hi) = if lo.is_finite() && hi > lo { (lo, hi) } else { (-1.0, 1.0) };
        let pad = 0.05 * (hi - lo);
        let mut chart = ChartBuilder::on(panel)
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(t0..t1, (lo - pad)..(hi + pad))?;
        chart.configure_mesh().y_desc(name).x_desc("time [s]").draw()?;
        // The filtered wrench under, the raw output over it, so both show where they agree.
        let filtered = RGBColor(120, 160, 230);
        chart
            .draw_series(LineSeries::new(
                ticks.iter().map(|(t, _, f)| (*t, f[axis])),
                filtered.stroke_width(4),
            ))?
            .label("filtered F_ff")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], filtered.stroke_width(4)));
        chart
            .draw_series(LineSeries::new(ticks.iter().map(|(t, r, _)| (*t, r[axis])), RED.stroke_width(1)))?
            .label("policy output F_df")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], RED.stroke_width(1)));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
    }
    root.present()?;
    Ok(())
}

/// Draws every plot that has data into `dir`; returns the files written.
pub fn draw_all(dir: &Path, meta: &Meta, rows: &[Row<'_>]) -> Result<Vec<PathBuf>, EvalError> {
    tacdiff_recorder::register_font()
        .map_err(|e| EvalError::Plot { path: dir.to_path_buf(), message: e.to_string() })?;
    let rr: Vec<ReportRow<'_>> = report_rows(meta, rows);
    let objs = objects(meta);
    let mut out = Vec::new();

    let cats: Vec<(String, Stats)> = rr
        .iter()
        .flat_map(|r| {
            objs.iter()
                .filter_map(move |o| r.stats(o).map(|s| (format!("{} / {}", r.name, paper::title(o)), s)))
        })
        .collect();
    if cats.iter().any(|(_, s)| !s.times_s.is_empty()) {
        let p = dir.join("time_boxplot.png");
        boxplot(&p, &cats).map_err(plot_err(&p))?;
        out.push(p);
    }

    let titles: Vec<String> = objs.iter().map(|o| paper::title(o)).collect();
    let eff: Vec<(String, Vec<f64>)> = rr
        .iter()
        .map(|r| {
            (r.name.clone(), objs.iter().map(|o| r.stats(o).map_or(f64::NAN, |s| s.efficiency())).collect())
        })
        .collect();
    if eff.iter().any(|(_, v)| v.iter().any(|x| x.is_finite())) {
        let p = dir.join("efficiency.png");
        grouped_bars(&p, "Efficiency (success rate / mean time)", "efficiency [1/s]", &titles, &eff)
            .map_err(plot_err(&p))?;
        out.push(p);
    }

    let pairs = ablation_pairs(&rr);
    if !pairs.is_empty() {
        let groups: Vec<String> =
            pairs.iter().map(|(a, _)| a.name.trim_end_matches(" ds").to_string()).collect();
        let ds: Vec<f64> = pairs.iter().map(|(a, _)| 100.0 * a.pooled(false).rate()).collect();
        let hold: Vec<f64> = pairs.iter().map(|(_, b)| 100.0 * b.pooled(false).rate()).collect();
        let p = dir.join("filter_ablation.png");
        grouped_bars(
            &p,
            "Filter ablation: success over all objects",
            "success [%]",
            &groups,
            &[("ds filter".into(), ds), ("hold (no filter)".into(), hold)],
        )
        .map_err(plot_err(&p))?;
        out.push(p);
    }

    let series = rate_series(&rr);
    if !series.is_empty() {
        let p = dir.join("success_vs_rate.png");
        rate_plot(&p, &series).map_err(plot_err(&p))?;
        out.push(p);
    }

    if let Some(ticks) = crate::filter_trial::read(dir) {
        let p = dir.join("filter_effect.png");
        filter_plot(&p, &ticks).map_err(plot_err(&p))?;
        out.push(p);
    }
    Ok(out)
}
