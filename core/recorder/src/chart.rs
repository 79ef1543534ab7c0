//! What the project's PNG plots share (`dataset plot`, `trace plot`, the depth panel): colours,
//! the y range that survives impact spikes, line clipping, phase shading, axes and tick labels,
//! so that every plot reads the same way and a fix to one is a fix to all.

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

/// An error while drawing.
pub type PlotErr = Box<dyn std::error::Error>;

/// A panel's chart: time [s] on x, one quantity on y.
pub type Chart<'a, 'b> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Line colours of the x, y and z components.
pub const AXIS: [RGBColor; 3] = [RGBColor(214, 39, 40), RGBColor(44, 160, 44), RGBColor(31, 119, 180)];

/// Band colours of the phases (drawn at 45 %), one slot per distinct label.
pub const SHADES: [RGBColor; 10] = [
    RGBColor(255, 187, 120),
    RGBColor(174, 199, 232),
    RGBColor(152, 223, 138),
    RGBColor(255, 152, 150),
    RGBColor(197, 176, 213),
    RGBColor(196, 156, 148),
    RGBColor(247, 182, 210),
    RGBColor(219, 219, 141),
    RGBColor(158, 218, 229),
    RGBColor(199, 199, 199),
];

/// The band colour of slot `slot`.
pub fn shade_colour(slot: usize) -> RGBColor {
    SHADES[slot % SHADES.len()]
}

/// Fractions of the samples left out of a panel's y range at each end.
const TAIL: f64 = 0.001;

/// A panel's y range: the values' 0.1 to 99.9 percentiles, padded, so that a few impact spikes
/// of hundreds of newtons do not flatten the rest of the episode; an end extends to the extreme
/// value when that lies within half the percentile span (nothing worth hiding). Also says whether
/// values fall outside the range (they are clipped). Non-finite values are ignored.
pub fn robust_range(values: impl Iterator<Item = f64>) -> (f64, f64, bool) {
    let mut v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return (-1.0, 1.0, false);
    }
    v.sort_unstable_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    let (min, max) = (v[0], v[v.len() - 1]);
    let (q0, q1) = (at(TAIL), at(1.0 - TAIL));
    let half = 0.5 * (q1 - q0);
    let lo = if q0 - min <= half { min } else { q0 };
    let hi = if max - q1 <= half { max } else { q1 };
    let span = hi - lo;
    let pad = if span > 1e-12 * lo.abs().max(1.0) {
        0.08 * span
    } else if lo != 0.0 {
        0.5 * lo.abs()
    } else {
        1.0
    };
    (lo - pad, hi + pad, lo > min || hi < max)
}

/// Shades the phases `(slot, start [s], end [s])` over the chart's whole height.
pub fn shade(
    chart: &mut Chart<'_, '_>,
    bands: &[(usize, f64, f64)],
    (t0, t1): (f64, f64),
    (lo, hi): (f64, f64),
) -> Result<(), PlotErr> {
    for &(slot, a, b) in bands {
        let c = shade_colour(slot).mix(0.45).filled();
        chart.draw_series(std::iter::once(Rectangle::new([(a.max(t0), lo), (b.min(t1), hi)], c)))?;
    }
    Ok(())
}

/// The grid and the left and bottom axes; only the `last` (lowest) panel names the time axis.
pub fn mesh(chart: &mut Chart<'_, '_>, y_desc: &str, last: bool) -> Result<(), PlotErr> {
    chart
        .configure_mesh()
        .x_desc(if last { "time [s]" } else { "" })
        .y_desc(y_desc)
        .label_style(("sans-serif", 17))
        .axis_desc_style(("sans-serif", 19))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.12))
        .x_labels(12)
        .y_labels(6)
        .x_label_formatter(&tick_t)
        .y_label_formatter(&tick)
        .draw()?;
    Ok(())
}

/// Cuts a polyline to the band `lo <= y <= hi`: the parts outside are dropped, a segment that
/// leaves the band ends its piece at the edge. Non-finite points break the line.
pub fn clip_to_band(pts: &[(f64, f64)], lo: f64, hi: f64) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut run: Vec<(f64, f64)> = Vec::new();
    let finish = |run: &mut Vec<(f64, f64)>, out: &mut Vec<Vec<(f64, f64)>>| {
        if run.len() >= 2 {
            out.push(std::mem::take(run));
        } else {
            run.clear();
        }
    };
    for w in pts.windows(2) {
        let (p, q) = (w[0], w[1]);
        if !(p.0.is_finite() && p.1.is_finite() && q.0.is_finite() && q.1.is_finite()) {
            finish(&mut run, &mut out);
            continue;
        }
        // Parameters s in [0, 1] of p + s (q - p) inside the band.
        let (mut s0, mut s1) = (0.0f64, 1.0f64);
        let dy = q.1 - p.1;
        for (edge, inside_below) in [(lo, false), (hi, true)] {
            if dy == 0.0 {
                let out_of_band = if inside_below { p.1 > edge } else { p.1 < edge };
                if out_of_band {
                    s0 = 1.0;
                    s1 = 0.0;
                }
                continue;
            }
            let s = (edge - p.1) / dy;
            // Entering the band at s when moving towards its inside.
            let entering = if inside_below { dy < 0.0 } else { dy > 0.0 };
            if entering { s0 = s0.max(s) } else { s1 = s1.min(s) }
        }
        if s0 > s1 {
            finish(&mut run, &mut out);
            continue;
        }
        let at = |s: f64| (p.0 + s * (q.0 - p.0), p.1 + s * dy);
        if s0 > 0.0 || run.is_empty() {
            finish(&mut run, &mut out);
            run.push(at(s0));
        }
        run.push(at(s1));
        if s1 < 1.0 {
            finish(&mut run, &mut out);
        }
    }
    finish(&mut run, &mut out);
    out
}

/// Breaks polylines (given with their pixel positions) where they turn back by more than 135
/// degrees. plotters draws a thick polyline as one polygon whose inner corner at a vertex lies
/// d / sin(angle / 2) from it: at the near-reversals of a single-tick spike that corner lands far
/// outside the panel (the lines through the headers). Pieces have no joins at their ends.
pub fn split_sharp_turns(
    runs: Vec<Vec<(f64, f64)>>,
    pixel: impl Fn(&(f64, f64)) -> (i32, i32),
) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::with_capacity(runs.len());
    for run in runs {
        // Consecutive points on one pixel are one vertex to plotters: keep the first.
        let mut pts: Vec<((f64, f64), (i32, i32))> = Vec::with_capacity(run.len());
        for p in run {
            let px = pixel(&p);
            if pts.last().is_none_or(|l| l.1 != px) {
                pts.push((p, px));
            }
        }
        let mut piece: Vec<(f64, f64)> = Vec::new();
        for i in 0..pts.len() {
            piece.push(pts[i].0);
            if i > 0 && i + 1 < pts.len() {
                let (a, b, c) = (pts[i - 1].1, pts[i].1, pts[i + 1].1);
                let d1 = (f64::from(b.0 - a.0), f64::from(b.1 - a.1));
                let d2 = (f64::from(c.0 - b.0), f64::from(c.1 - b.1));
                let dot = d1.0 * d2.0 + d1.1 * d2.1;
                let norm = (d1.0.hypot(d1.1)) * (d2.0.hypot(d2.1));
                if dot < -std::f64::consts::FRAC_1_SQRT_2 * norm {
                    out.push(std::mem::take(&mut piece));
                    piece.push(pts[i].0);
                }
            }
        }
        if piece.len() >= 2 {
            out.push(piece);
        }
    }
    out
}

/// A tick label: up to four significant digits, no `-0`.
pub fn tick(v: &f64) -> String {
    let v = *v;
    if v.abs() < 1e-12 {
        return "0".into();
    }
    let digits = (3 - v.abs().log10().floor() as i32).clamp(0, 8) as usize;
    let s = format!("{v:.digits$}");
    let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
    if s == "-0" { "0".into() } else { s }
}

/// A time tick label [s]: millisecond resolution, no trailing zeros.
pub fn tick_t(v: &f64) -> String {
    let s = format!("{v:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}
