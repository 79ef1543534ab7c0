//! `tacdiff trace plot`: one trial's trace CSV as a PNG: insertion depth, external wrench, and
//! the feed-forward wrench against the policy's output, the active primitive shaded, the end
//! reason (from the trial summary written beside the trace) in the title.

use super::trace_csv::{TraceData, read};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use tacdiff_recorder::chart::{AXIS, Chart, PlotErr, mesh, robust_range, shade, shade_colour};

/// Picture size [px].
pub const WIDTH: u32 = 1600;
/// Picture size [px].
pub const HEIGHT: u32 = 1400;
const HEADER: u32 = 112;
/// Lines are one pixel wide: plotters draws a wider polyline as a polygon whose corners at the
/// near-reversals of a contact spike land far outside the panel.
const LINE_WIDTH: u32 = 1;
/// Most points drawn per line (a 15 s trial has 15,000 rows).
const MAX_POINTS: usize = 4000;

/// `tacdiff trace plot TRACE.csv [-o FILE.png]`.
pub fn run(csv: &Path, out: Option<&Path>) -> anyhow::Result<ExitCode> {
    let png = out.map_or_else(|| csv.with_extension("png"), Path::to_path_buf);
    super::outputs::check_file(&png, "-o")?;
    let data = read(csv)?;
    let title = title(csv)?;
    tacdiff_recorder::register_font()?;
    draw(&data, &title, &png).map_err(|e| anyhow::anyhow!("{}: {e}", png.display()))?;
    println!("{}", png.display());
    Ok(ExitCode::SUCCESS)
}

/// The trial summary `tacdiff run` writes beside a trace (`trace-seed-K.json`).
fn summary_path(csv: &Path) -> PathBuf {
    csv.with_extension("json")
}

/// `trace-seed-3: success - success in corner_insert (phase push) at 5.912 s, depth 0.0201 m`.
fn title(csv: &Path) -> anyhow::Result<String> {
    let name =
        csv.file_stem().map_or_else(|| csv.display().to_string(), |s| s.to_string_lossy().into_owned());
    let side = summary_path(csv);
    let text = match std::fs::read_to_string(&side) {
        Ok(t) => t,
        Err(_) => {
            return Ok(format!("{name} - end reason not recorded (no {} beside the trace)", side.display()));
        }
    };
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{}:{}: {e}", side.display(), e.line()))?;
    let field = |k: &str| {
        v.get(k).ok_or_else(|| {
            anyhow::anyhow!("{}: no `{k}` key (a trial summary of `tacdiff run --trace`)", side.display())
        })
    };
    let success = field("success")?.as_bool().unwrap_or(false);
    let end = field("end")?.as_str().unwrap_or("?").to_string();
    Ok(format!("{name}: {} - {end}", if success { "success" } else { "failure" }))
}

/// Runs of rows in one primitive and phase: (label, start row, end row exclusive); the label
/// is the primitive's name, with its sub-phase when it reports one (`corner_insert: tilt`).
fn runs(d: &TraceData) -> Vec<(String, usize, usize)> {
    let mut out: Vec<(String, usize, usize)> = Vec::new();
    for (i, (p, ph)) in d.primitive.iter().zip(&d.phase).enumerate() {
        let label = if p == ph { p.clone() } else { format!("{p}: {ph}") };
        match out.last_mut() {
            Some(last) if last.0 == label => last.2 = i + 1,
            _ => out.push((label, i, i + 1)),
        }
    }
    out
}

/// A panel's y range over some columns times `scale` (see [`robust_range`]).
fn range(cols: &[&[f64]], scale: f64) -> (f64, f64, bool) {
    robust_range(cols.iter().flat_map(|c| c.iter()).map(|x| x * scale))
}

/// Points of a line, at most [`MAX_POINTS`], held inside `lo..hi`.
fn points(time: &[f64], values: &[f64], scale: f64, (lo, hi): (f64, f64)) -> Vec<(f64, f64)> {
    let step = (time.len() / MAX_POINTS).max(1);
    time.iter()
        .zip(values)
        .step_by(step)
        .map(|(t, v)| (*t, (v * scale).clamp(lo, hi)))
        .filter(|p| p.1.is_finite())
        .collect()
}

/// One line of a panel.
struct Line<'a> {
    name: String,
    values: &'a [f64],
    color: RGBColor,
    dashed: bool,
}

struct PanelDef<'a> {
    title: &'a str,
    left_unit: &'a str,
    left: Vec<Line<'a>>,
    right_unit: Option<&'a str>,
    right: Vec<Line<'a>>,
    scale: f64,
}

fn lines<'a>(d: &'a TraceData, cols: [&str; 3], label: &str, dashed: bool) -> Vec<Line<'a>> {
    cols.iter()
        .zip(AXIS)
        .map(|(c, color)| Line { name: format!("{label}{c}"), values: d.column(c), color, dashed })
        .collect()
}

fn both<'a>(mut a: Vec<Line<'a>>, b: Vec<Line<'a>>) -> Vec<Line<'a>> {
    a.extend(b);
    a
}

fn draw_line<'a>(
    chart: &mut Chart<'a, 'a>,
    time: &[f64],
    line: &Line<'_>,
    scale: f64,
    band: (f64, f64),
) -> Result<(), PlotErr> {
    let pts = points(time, line.values, scale, band);
    let style = line.color.stroke_width(LINE_WIDTH);
    let color = line.color;
    let name = line.name.clone();
    if line.dashed {
        chart.draw_series(DashedLineSeries::new(pts, 8, 5, style))?.label(name).legend(move |(x, y)| {
            EmptyElement::at((x, y))
                + PathElement::new(vec![(0, 0), (10, 0)], color.stroke_width(3))
                + PathElement::new(vec![(16, 0), (26, 0)], color.stroke_width(3))
        });
    } else {
        chart.draw_series(LineSeries::new(pts, style))?.label(name).legend(move |(x, y)| {
            EmptyElement::at((x, y)) + PathElement::new(vec![(0, 0), (26, 0)], color.stroke_width(3))
        });
    }
    Ok(())
}

fn panel(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    d: &TraceData,
    shades: &[(usize, f64, f64)],
    p: &PanelDef<'_>,
    last: bool,
) -> Result<(), PlotErr> {
    let time = d.column("time_s");
    let t0 = time.first().copied().unwrap_or(0.0);
    let t1 = time.last().copied().unwrap_or(1.0).max(t0 + 1e-3);
    let left: Vec<&[f64]> = p.left.iter().map(|l| l.values).collect();
    let (l0, l1, l_clipped) = range(&left, p.scale);
    let right: Vec<&[f64]> = p.right.iter().map(|l| l.values).collect();
    let (r0, r1, r_clipped) = range(&right, 1.0);
    let title = if l_clipped || r_clipped {
        format!("{} (peaks beyond the 0.1-99.9 percentiles clipped)", p.title)
    } else {
        p.title.to_string()
    };
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 22))
        .margin_left(10)
        .margin_right(10)
        .x_label_area_size(if last { 45 } else { 25 })
        .y_label_area_size(85)
        // The same on every panel, so that their time axes line up.
        .right_y_label_area_size(85)
        .build_cartesian_2d(t0..t1, l0..l1)?
        .set_secondary_coord(t0..t1, r0..r1);
    shade(&mut chart, shades, (t0, t1), (l0, l1))?;
    mesh(&mut chart, p.left_unit, last)?;
    for l in &p.left {
        draw_line(&mut chart, time, l, p.scale, (l0, l1))?;
    }
    if let Some(unit) = p.right_unit {
        chart
            .configure_secondary_axes()
            .y_desc(unit)
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 18))
            .y_labels(6)
            .draw()?;
        for l in &p.right {
            let pts = points(time, l.values, 1.0, (r0, r1));
            let color = l.color;
            chart
                .draw_secondary_series(DashedLineSeries::new(pts, 8, 5, color.stroke_width(LINE_WIDTH)))?
                .label(l.name.clone())
                .legend(move |(x, y)| {
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(0, 0), (10, 0)], color.stroke_width(3))
                        + PathElement::new(vec![(16, 0), (26, 0)], color.stroke_width(3))
                });
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font(("sans-serif", 15))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .legend_area_size(32)
        .draw()?;
    Ok(())
}

fn draw(d: &TraceData, title: &str, png: &Path) -> Result<(), PlotErr> {
    let root = BitMapBackend::new(png, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE)?;
    let (header, body) = root.split_vertically(HEADER);
    header.draw_text(title, &("sans-serif", 26).into_text_style(&header), (20, 12))?;
    // The active primitive, one colour per name, with its legend in the header.
    let time = d.column("time_s");
    let dt = if time.len() > 1 { time[1] - time[0] } else { 1e-3 };
    let mut names: Vec<String> = Vec::new();
    let mut shades = Vec::new();
    for (label, a, b) in runs(d) {
        let slot = names.iter().position(|n| *n == label).unwrap_or_else(|| {
            names.push(label);
            names.len() - 1
        });
        shades.push((slot, time[a], time[b - 1] + dt));
    }
    let style = ("sans-serif", 18).into_text_style(&header);
    let (mut x, mut y) = (20i32, 54i32);
    header.draw_text("active primitive:", &style, (x, y))?;
    x += 150;
    for (slot, n) in names.iter().enumerate() {
        let w = 38 + header.estimate_text_size(n, &style)?.0 as i32 + 26;
        if x + w > WIDTH as i32 {
            (x, y) = (170, y + 28);
        }
        let c = shade_colour(slot);
        header.draw(&Rectangle::new([(x, y - 2), (x + 30, y + 18)], c.mix(0.45).filled()))?;
        header.draw(&Rectangle::new([(x, y - 2), (x + 30, y + 18)], BLACK.mix(0.3)))?;
        header.draw_text(n, &style, (x + 38, y))?;
        x += w;
    }
    let defs = [
        PanelDef {
            title: "Insertion depth along the nominal hole axis",
            left_unit: "depth [mm]",
            left: vec![Line {
                name: "depth".into(),
                values: d.column("depth_m"),
                color: AXIS[2],
                dashed: false,
            }],
            right_unit: None,
            right: Vec::new(),
            scale: 1e3,
        },
        PanelDef {
            title: "External wrench (measured): forces solid, torques dashed",
            left_unit: "force [N]",
            left: lines(d, ["f_ext_x", "f_ext_y", "f_ext_z"], "", false),
            right_unit: Some("torque [Nm]"),
            right: lines(d, ["tau_ext_x", "tau_ext_y", "tau_ext_z"], "", true),
            scale: 1.0,
        },
        PanelDef {
            title: "Feed-forward force commanded (solid) vs the policy's output (dashed)",
            left_unit: "force [N]",
            left: both(
                lines(d, ["ff_fx", "ff_fy", "ff_fz"], "", false),
                lines(d, ["df_fx", "df_fy", "df_fz"], "", true),
            ),
            right_unit: None,
            right: Vec::new(),
            scale: 1.0,
        },
        PanelDef {
            title: "Feed-forward torque commanded (solid) vs the policy's output (dashed)",
            left_unit: "torque [Nm]",
            left: both(
                lines(d, ["ff_tx", "ff_ty", "ff_tz"], "", false),
                lines(d, ["df_tx", "df_ty", "df_tz"], "", true),
            ),
            right_unit: None,
            right: Vec::new(),
            scale: 1.0,
        },
    ];
    let areas = body.split_evenly((defs.len(), 1));
    for (i, (area, p)) in areas.iter().zip(&defs).enumerate() {
        panel(area, d, &shades, p, i + 1 == defs.len())?;
    }
    root.present()?;
    Ok(())
}
