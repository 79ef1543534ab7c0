//! [`plot_episode`]: one episode's depth and 24 signals against time, the phases (the `phase` column:
//! primitives and their sub-phases) shaded.

use crate::chart::{
    AXIS, PlotErr, clip_to_band, mesh, robust_range, shade, shade_colour, split_sharp_turns, tick,
};
use crate::error::{RecorderError, Result};
use crate::phase::{Phase, phases};
use crate::read::{EpisodeFrames, read_episode};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::OnceLock;

/// DejaVu Sans (Bitstream Vera licence, `assets/DejaVuSans-LICENSE.txt`).
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The embedded font could not be registered (its bytes are not a font plotters reads).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the embedded font could not be read")]
pub struct FontError;

/// Registers the embedded font as `sans-serif` once; plotters draws no text without it.
pub fn register_font() -> Result<(), FontError> {
    static DONE: OnceLock<Result<(), FontError>> = OnceLock::new();
    *DONE.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).map_err(|_| FontError)
    })
}

const WIDTH: u32 = 1800;
const HEIGHT: u32 = 1950;
const HEADER: u32 = 110;

struct Panel<'a> {
    title: &'a str,
    left: (&'a str, &'a [&'a str; 3]),
    right: (&'a str, &'a [&'a str; 3]),
    /// Columns into the frame's 24 values (18 observation, then 6 action).
    left_cols: [usize; 3],
    right_cols: [usize; 3],
}

fn value(f: &EpisodeFrames, i: usize, c: usize) -> f64 {
    if c < 18 { f64::from(f.state[i][c]) } else { f64::from(f.action[i][c - 18]) }
}

/// A panel's y range over frame columns `cols` (see [`crate::chart::robust_range`]).
fn range(f: &EpisodeFrames, cols: &[usize; 3]) -> (f64, f64, bool) {
    robust_range((0..f.time_s.len()).flat_map(|i| cols.iter().map(move |&c| value(f, i, c))))
}

fn draw_panel(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    f: &EpisodeFrames,
    phases: &[Phase],
    p: &Panel<'_>,
    last: bool,
) -> std::result::Result<(), PlotErr> {
    let t0 = f.time_s.first().map_or(0.0, |t| f64::from(*t));
    let t1 = f.time_s.last().map_or(1.0, |t| f64::from(*t)).max(t0 + 1e-3);
    let (l0, l1, l_clipped) = range(f, &p.left_cols);
    let (r0, r1, r_clipped) = range(f, &p.right_cols);
    let title = if l_clipped || r_clipped {
        format!("{} (peaks beyond the 0.1-99.9 percentiles clipped)", p.title)
    } else {
        p.title.to_string()
    };
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 24))
        .margin_left(10)
        .margin_right(10)
        .margin_top(4)
        .x_label_area_size(if last { 50 } else { 28 })
        .y_label_area_size(95)
        .right_y_label_area_size(95)
        .build_cartesian_2d(t0..t1, l0..l1)?
        .set_secondary_coord(t0..t1, r0..r1);
    let bands: Vec<(usize, f64, f64)> = phases.iter().map(|p| (p.slot, p.start_s, p.end_s)).collect();
    shade(&mut chart, &bands, (t0, t1), (l0, l1))?;
    mesh(&mut chart, p.left.0, last)?;
    chart
        .configure_secondary_axes()
        .y_desc(p.right.0)
        .label_style(("sans-serif", 17))
        .axis_desc_style(("sans-serif", 19))
        .y_labels(6)
        .y_label_formatter(&tick)
        .draw()?;
    let n = f.time_s.len();
    let step = (n / 6000).max(1);
    let series = |c: usize| -> Vec<(f64, f64)> {
        (0..n).step_by(step).map(|i| (f64::from(f.time_s[i]), value(f, i, c))).collect()
    };
    for (k, &color) in AXIS.iter().enumerate() {
        let runs = clip_to_band(&series(p.left_cols[k]), l0, l1);
        let runs = split_sharp_turns(runs, |q| chart.backend_coord(q));
        let style = color.stroke_width(2);
        chart
            .draw_series(runs.into_iter().map(|r| PathElement::new(r, style)))?
            .label(p.left.1[k])
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 30, y)], color.stroke_width(3)));
    }
    for (k, &color) in AXIS.iter().enumerate() {
        let runs = clip_to_band(&series(p.right_cols[k]), r0, r1);
        let runs = split_sharp_turns(runs, |q| chart.borrow_secondary().backend_coord(q));
        let style = color.stroke_width(2);
        chart
            .draw_secondary_series(runs.into_iter().flat_map(|r| DashedLineSeries::new(r, 7, 5, style)))?
            .label(p.right.1[k])
            .legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (11, 0)], color.stroke_width(3))
                    + PathElement::new(vec![(18, 0), (30, 0)], color.stroke_width(3))
            });
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font(("sans-serif", 16))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .legend_area_size(36)
        .draw()?;
    Ok(())
}

fn draw(f: &EpisodeFrames, png: &Path) -> std::result::Result<(), PlotErr> {
    let root = BitMapBackend::new(png, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE)?;
    let (header, body) = root.split_vertically(HEADER);
    let (phases, labels) = phases(f);
    let duration = f.time_s.last().map_or(0.0, |t| f64::from(*t));
    let title = format!(
        "Episode {}{} - {} - {} frames at 1 kHz, {:.3} s",
        f.episode_index,
        f.seed.map_or(String::new(), |s| format!(" (seed {s})")),
        if f.success { "success" } else { "failure" },
        f.time_s.len(),
        duration
    );
    let title_style = ("sans-serif", 30).into_text_style(&header);
    header.draw_text(&title, &title_style, (20, 12))?;
    let (title_w, _) = header.estimate_text_size(&title, &title_style)?;
    let style = ("sans-serif", 19).into_text_style(&header);
    let mut x = 20i32;
    let y = 62i32;
    header.draw_text("phases:", &style, (x, y))?;
    x += 85;
    for (slot, label) in labels.iter().enumerate() {
        let c = shade_colour(slot);
        header.draw(&Rectangle::new([(x, y - 2), (x + 34, y + 20)], c.mix(0.45).filled()))?;
        header.draw(&Rectangle::new([(x, y - 2), (x + 34, y + 20)], BLACK.mix(0.3)))?;
        header.draw_text(label, &style, (x + 42, y))?;
        let (w, _) = header.estimate_text_size(label, &style)?;
        x += 42 + w as i32 + 28;
    }
    let key = "lines: x red, y green, z blue; forces / linear solid (left axis), torques / angular dashed (right axis)";
    let (kw, _) = header.estimate_text_size(key, &style)?;
    // On the title's line, right-aligned (the phase legend below may be as wide as the figure).
    let key_x = (WIDTH as i32 - kw as i32 - 20).max(20 + title_w as i32 + 30);
    header.draw_text(key, &style.color(&BLACK.mix(0.7)), (key_x, 18))?;
    let panels = body.split_evenly((5, 1));
    let defs = [
        Panel {
            title: "External wrench (observation)",
            left: ("force [N]", &["f_ext_x", "f_ext_y", "f_ext_z"]),
            right: ("torque [Nm]", &["tau_ext_x", "tau_ext_y", "tau_ext_z"]),
            left_cols: [0, 1, 2],
            right_cols: [3, 4, 5],
        },
        Panel {
            title: "Internal wrench (observation)",
            left: ("force [N]", &["f_in_x", "f_in_y", "f_in_z"]),
            right: ("torque [Nm]", &["tau_in_x", "tau_in_y", "tau_in_z"]),
            left_cols: [6, 7, 8],
            right_cols: [9, 10, 11],
        },
        Panel {
            title: "End-effector twist (observation)",
            left: ("velocity [m/s]", &["v_x", "v_y", "v_z"]),
            right: ("angular velocity [rad/s]", &["omega_x", "omega_y", "omega_z"]),
            left_cols: [12, 13, 14],
            right_cols: [15, 16, 17],
        },
        Panel {
            title: "Action: feed-forward wrench",
            left: ("force [N]", &["f_x", "f_y", "f_z"]),
            right: ("torque [Nm]", &["tau_x", "tau_y", "tau_z"]),
            left_cols: [18, 19, 20],
            right_cols: [21, 22, 23],
        },
    ];
    crate::plot_depth::draw_depth_panel(&panels[0], f, &phases, false)?;
    for (i, (area, p)) in panels[1..].iter().zip(&defs).enumerate() {
        draw_panel(area, f, &phases, p, i == defs.len() - 1)?;
    }
    root.present()?;
    Ok(())
}

/// Draws episode `episode` of the dataset at `dataset_dir` into a PNG: insertion depth, external
/// wrench, internal wrench, twist and action against time, the phases shaded with a legend.
pub fn plot_episode(dataset_dir: &Path, episode: u64, png_path: &Path) -> Result<()> {
    let frames = read_episode(dataset_dir, episode)?;
    plot_frames(&frames, png_path)
}

/// Draws already-read frames into a PNG (see [`plot_episode`]).
pub fn plot_frames(frames: &EpisodeFrames, png_path: &Path) -> Result<()> {
    let plot_err = |message: String| RecorderError::Plot { path: png_path.to_path_buf(), message };
    if frames.time_s.is_empty() {
        return Err(plot_err(format!("episode {} has no frames", frames.episode_index)));
    }
    register_font().map_err(|e| plot_err(e.to_string()))?;
    if let Some(parent) = png_path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(crate::error::io(parent))?;
    }
    draw(frames, png_path).map_err(|e| plot_err(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_keeps_the_band_and_cuts_at_its_edges() {
        // A single-tick spike to 100 between samples at 0, inside a band of [-1, 1].
        let pts = [(0.0, 0.0), (1.0, 0.0), (2.0, 100.0), (3.0, 0.0), (4.0, 0.5)];
        let runs = clip_to_band(&pts, -1.0, 1.0);
        assert_eq!(runs.len(), 2, "{runs:?}");
        assert_eq!(runs[0], vec![(0.0, 0.0), (1.0, 0.0), (1.01, 1.0)]);
        assert_eq!(runs[1][0], (2.99, 1.0));
        assert_eq!(runs[1][runs[1].len() - 1], (4.0, 0.5));
        for r in &runs {
            assert!(r.iter().all(|p| (-1.0..=1.0).contains(&p.1)), "{r:?}");
        }
        // Wholly outside: nothing; a NaN breaks the line.
        assert!(clip_to_band(&[(0.0, 5.0), (1.0, 6.0)], -1.0, 1.0).is_empty());
        let runs =
            clip_to_band(&[(0.0, 0.0), (1.0, 0.0), (2.0, f64::NAN), (3.0, 0.0), (4.0, 0.0)], -1.0, 1.0);
        assert_eq!(runs.len(), 2);
    }

    #[test]
    fn sharp_turns_break_the_line_and_gentle_ones_do_not() {
        let px = |p: &(f64, f64)| ((p.0 * 10.0) as i32, (p.1 * 10.0) as i32);
        // Up and straight back down (a spike): two pieces, each a straight line.
        let spike = vec![(0.0, 0.0), (1.0, 0.0), (1.1, 50.0), (1.2, 0.0), (2.0, 0.0)];
        let pieces = split_sharp_turns(vec![spike], px);
        assert_eq!(pieces.len(), 2, "{pieces:?}");
        // A right angle and repeated pixels: one piece.
        let bend = vec![(0.0, 0.0), (1.0, 0.0), (1.0, 0.0), (1.0, 1.0)];
        let pieces = split_sharp_turns(vec![bend], px);
        assert_eq!(pieces, vec![vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)]]);
    }

    #[test]
    fn the_range_ignores_rare_spikes_but_not_the_bulk() {
        let mut f = EpisodeFrames::default();
        for i in 0..10_000 {
            f.time_s.push(i as f32 * 1e-3);
            let mut s = [0.0f32; 18];
            s[0] = (i as f32 * 0.01).sin();
            if i == 5000 {
                s[0] = -350.0;
            }
            f.state.push(s);
            f.action.push([0.0; 6]);
        }
        let (lo, hi, clipped) = range(&f, &[0, 1, 2]);
        assert!(clipped);
        assert!(lo > -2.0 && lo < -1.0 && hi > 1.0 && hi < 2.0, "{lo} {hi}");
        // Without the spike nothing is clipped and the whole signal shows.
        f.state[5000][0] = 0.0;
        let (lo, hi, clipped) = range(&f, &[0, 1, 2]);
        assert!(!clipped && lo < -1.0 && hi > 1.0);
    }
}
