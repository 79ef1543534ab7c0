//! The depth panel of [`crate::plot_episode`]: how far the TCP is into the hole, the quantity the
//! success check judges, so a reader sees at a glance where an episode stalled (on the lip, part
//! way in) without reading positions off the pose.

use crate::chart::{PlotErr, clip_to_band, mesh, shade, split_sharp_turns};
use crate::phase::Phase;
use crate::read::EpisodeFrames;
use plotters::coord::Shift;
use plotters::prelude::*;

/// Index of z in `observation.pose` (position [m], then rotation vector [rad]).
const Z: usize = 2;

/// Depth [mm] of frame `i`: the TCP's z in the nominal hole frame, whose z axis points into the
/// hole from its entry face. The perturbation moves the true hole in x, y and yaw only, so this is
/// also the depth in the true hole.
fn depth_mm(f: &EpisodeFrames, i: usize) -> f64 {
    1e3 * f64::from(f.pose[i][Z])
}

/// The depth line: (time [s], depth [mm]) at most about 6000 points (a PNG row has fewer
/// pixels), or `None` when the dataset has no pose column.
pub(crate) fn depth_series(f: &EpisodeFrames) -> Option<Vec<(f64, f64)>> {
    let n = f.time_s.len();
    if n == 0 || f.pose.len() != n {
        return None;
    }
    let step = (n / 6000).max(1);
    Some((0..n).step_by(step).map(|i| (f64::from(f.time_s[i]), depth_mm(f, i))).collect())
}

/// Draws the depth panel; a dataset written before `observation.pose` existed (schema version
/// below 3) gets a panel that says so instead of a line.
pub(crate) fn draw_depth_panel(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    f: &EpisodeFrames,
    phases: &[Phase],
    last: bool,
) -> Result<(), PlotErr> {
    let t0 = f.time_s.first().map_or(0.0, |t| f64::from(*t));
    let t1 = f.time_s.last().map_or(1.0, |t| f64::from(*t)).max(t0 + 1e-3);
    let series = depth_series(f);
    let have = series.is_some();
    let (lo, hi) = match &series {
        Some(pts) => {
            // The hole entry (0) always shows, so "short of the hole" reads at a glance.
            let (mut lo, mut hi) = (0.0f64, 0.0f64);
            for (_, d) in pts.iter().filter(|p| p.1.is_finite()) {
                lo = lo.min(*d);
                hi = hi.max(*d);
            }
            let pad = 0.08 * (hi - lo).max(0.1);
            (lo - pad, hi + pad)
        }
        None => (-1.0, 1.0),
    };
    let title = if have {
        "Insertion depth (TCP z in the hole frame, from observation.pose; 0 = hole entry)"
    } else {
        "Insertion depth: not in this dataset (observation.pose arrived in schema version 3)"
    };
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 24))
        .margin_left(10)
        .margin_right(105)
        .margin_top(4)
        .x_label_area_size(if last { 50 } else { 28 })
        .y_label_area_size(95)
        .build_cartesian_2d(t0..t1, lo..hi)?;
    let bands: Vec<(usize, f64, f64)> = phases.iter().map(|p| (p.slot, p.start_s, p.end_s)).collect();
    shade(&mut chart, &bands, (t0, t1), (lo, hi))?;
    mesh(&mut chart, "depth [mm]", last)?;
    let Some(pts) = series else {
        return Ok(());
    };
    chart.draw_series(DashedLineSeries::new([(t0, 0.0), (t1, 0.0)], 7, 5, BLACK.mix(0.5).stroke_width(1)))?;
    let runs = split_sharp_turns(clip_to_band(&pts, lo, hi), |q| chart.backend_coord(q));
    let style = BLACK.stroke_width(2);
    chart.draw_series(runs.into_iter().map(|r| PathElement::new(r, style)))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_is_pose_z_in_millimetres_and_absent_without_a_pose() {
        let mut f = EpisodeFrames::default();
        for i in 0..10 {
            f.time_s.push(i as f32 * 1e-3);
            f.pose.push([0.001, -0.002, 0.0005 * i as f32, 0.0, 0.0, 0.1]);
        }
        let pts = depth_series(&f).expect("a pose column");
        assert_eq!(pts.len(), 10);
        assert!((pts[4].1 - 2.0).abs() < 1e-4, "{:?}", pts[4]);
        assert!((pts[9].0 - 0.009).abs() < 1e-6);
        // A dataset before schema version 3 has frames but no pose.
        f.pose.clear();
        assert!(depth_series(&f).is_none());
        // Long episodes are thinned for the picture, not truncated.
        let mut long = EpisodeFrames::default();
        for i in 0..20_000 {
            long.time_s.push(i as f32 * 1e-3);
            long.pose.push([0.0; 6]);
        }
        let pts = depth_series(&long).expect("a pose column");
        assert!(pts.len() <= 6700 && pts.len() >= 6000, "{}", pts.len());
        assert!(pts.last().is_some_and(|p| p.0 > 19.9));
    }
}
