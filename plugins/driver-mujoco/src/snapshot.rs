//! Side-view pictures of a trial (PNG): the peg's outline over a section of the hole block, in
//! the hole's x-z and y-z planes. MuJoCo's offscreen renderer needs an OpenGL context, which these
//! headless machines lack, so the view is drawn with plotters.
//!
//! Text uses the `sans-serif` font the caller registered with plotters (the `tacdiff` binary
//! registers its embedded one once, for every plot); when none is, DejaVu Sans read from the system
//! (`/usr/share/fonts/truetype/dejavu/`), when present; without either the picture has no text.
//! Both panels draw millimetres to one scale, horizontal and vertical alike.

use crate::SceneError;
use crate::driver::MujocoDriver;
use crate::object::ObjectSpec;
use crate::scene::{BOTTOM_THICKNESS, block_half_width};
use nalgebra::Point3;
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;
use tacdiff_core::spatial::Pose;

const FONT_PATHS: [&str; 2] =
    ["/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf", "/usr/share/fonts/dejavu/DejaVuSans.ttf"];

/// Whether text can be drawn: a `sans-serif` font is registered already, or a system one could
/// be (once).
fn font_ready() -> bool {
    if ("sans-serif", 16).into_font().box_size("x").is_ok() {
        return true;
    }
    static READY: OnceLock<bool> = OnceLock::new();
    *READY.get_or_init(|| {
        for p in FONT_PATHS {
            if let Ok(bytes) = std::fs::read(p) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        false
    })
}

/// Writes a side view of the driver's current state (peg and true hole) to `path`.
pub fn snapshot_png(driver: &MujocoDriver, path: &Path, title: &str) -> Result<(), SceneError> {
    side_view_png(driver.object(), &driver.peg_in_hole(), path, title)
}

/// Writes a side view of a peg at `peg_in_hole` (the TCP pose in the hole frame, e.g. from a
/// recorded trial: `true_hole.inverse() * tcp_pose`) to `path`.
pub fn side_view_png(
    object: &ObjectSpec,
    peg_in_hole: &Pose,
    path: &Path,
    title: &str,
) -> Result<(), SceneError> {
    let io = |e: String| SceneError::Io(format!("{}: {e}", path.display()));
    let text = font_ready();
    let root = BitMapBackend::new(path, (1000, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| io(e.to_string()))?;
    let (head, body) = root.split_vertically(if text { 50 } else { 5 });
    if text {
        let t = peg_in_hole.translation.vector;
        let line = format!(
            "{title}   {}: depth {:.3} mm, offset x {:.3} y {:.3} mm, tilt {:.3} deg",
            object.name,
            t.z * 1e3,
            t.x * 1e3,
            t.y * 1e3,
            peg_in_hole.rotation.angle().to_degrees()
        );
        head.draw(&Text::new(line, (10, 15), ("sans-serif", 18).into_font()))
            .map_err(|e| io(e.to_string()))?;
    }
    let (left, right) = body.split_horizontally(500);
    for (area, axis) in [(left, 0usize), (right, 1usize)] {
        panel(&area, object, peg_in_hole, axis, text).map_err(io)?;
    }
    root.present().map_err(|e| io(e.to_string()))?;
    Ok(())
}

/// One panel: horizontal = hole x (axis 0) or y (axis 1) [mm], vertical = height above the entry
/// (-z) [mm].
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    obj: &ObjectSpec,
    peg: &Pose,
    axis: usize,
    text: bool,
) -> Result<(), String> {
    let w = block_half_width(obj) * 1e3;
    let depth = obj.hole_depth_m * 1e3;
    let top = (obj.length_m * 1e3 + 10.0).max(-peg.translation.z * 1e3 + obj.length_m * 1e3 + 5.0);
    let floor = -(depth + BOTTOM_THICKNESS * 1e3 + 3.0);
    // The caption is drawn here, not by the chart: building a chart then draws nothing, so it can
    // be built once to measure its plotting area.
    let (caption, rest) = area.split_vertically(if text { CAPTION_PX } else { 0 });
    if text {
        let name = if axis == 0 { "x-z section (mm)" } else { "y-z section (mm)" };
        caption
            .draw(&Text::new(
                name,
                (MARGIN_PX as i32 + Y_LABELS_PX as i32, 4),
                ("sans-serif", 16).into_font(),
            ))
            .map_err(|e| e.to_string())?;
    }
    let (labels_x, labels_y) = if text { (X_LABELS_PX, Y_LABELS_PX) } else { (0, 0) };
    let mut builder = ChartBuilder::on(&rest);
    builder.margin(MARGIN_PX).x_label_area_size(labels_x).y_label_area_size(labels_y);
    let probe = builder.build_cartesian_2d(0.0..1.0, 0.0..1.0).map_err(|e| e.to_string())?;
    let (pw, ph) = probe.plotting_area().dim_in_pixel();
    let px = (f64::from(pw.max(1)), f64::from(ph.max(1)));
    let (x_range, z_range) = equal_scale((-w * 1.1, w * 1.1), (floor, top), px);
    let mut chart =
        builder.build_cartesian_2d(x_range.0..x_range.1, z_range.0..z_range.1).map_err(|e| e.to_string())?;
    if text {
        chart.configure_mesh().disable_mesh().draw().map_err(|e| e.to_string())?;
    }
    // The block's section through the hole axis: solid where the plane leaves the hole.
    let grey = RGBColor(120, 130, 150);
    let n = 400;
    let mut x0: Option<f64> = None;
    for i in 0..=n {
        let u = -w + 2.0 * w * i as f64 / n as f64;
        let (x, y) = if axis == 0 { (u, 0.0) } else { (0.0, u) };
        let solid = i < n && obj.outside_hole(x * 1e-3, y * 1e-3) > 0.0;
        match (solid, x0) {
            (true, None) => x0 = Some(u),
            (false, Some(a)) => {
                chart
                    .draw_series(std::iter::once(Rectangle::new([(a, 0.0), (u, -depth)], grey.filled())))
                    .map_err(|e| e.to_string())?;
                x0 = None;
            }
            _ => {}
        }
    }
    let bottom = -(depth + BOTTOM_THICKNESS * 1e3);
    chart
        .draw_series(std::iter::once(Rectangle::new([(-w, -depth), (w, bottom)], grey.filled())))
        .map_err(|e| e.to_string())?;
    // The peg: convex hull of its boundary samples at the tip and the top, projected.
    let mut pts: Vec<(f64, f64)> = Vec::new();
    for s in obj.profile_samples() {
        for z in [0.0, -obj.length_m] {
            let p = peg * Point3::new(s[0], s[1], z);
            let h = if axis == 0 { p.x } else { p.y };
            pts.push((h * 1e3, -p.z * 1e3));
        }
    }
    let hull = convex_hull(pts);
    let orange = RGBColor(230, 140, 50);
    chart
        .draw_series(std::iter::once(Polygon::new(hull.clone(), orange.mix(0.85).filled())))
        .map_err(|e| e.to_string())?;
    let mut outline = hull;
    if let Some(f) = outline.first().copied() {
        outline.push(f);
    }
    chart
        .draw_series(std::iter::once(PathElement::new(outline, BLACK.stroke_width(1))))
        .map_err(|e| e.to_string())?;
    // The hole axis.
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(0.0, bottom), (0.0, top)],
            RGBColor(0, 150, 0).stroke_width(1),
        )))
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// Height of a panel's caption [px].
const CAPTION_PX: u32 = 24;
/// Margin around a panel's chart [px].
const MARGIN_PX: u32 = 10;
/// Room for the horizontal axis's labels [px].
const X_LABELS_PX: u32 = 30;
/// Room for the vertical axis's labels [px].
const Y_LABELS_PX: u32 = 40;

/// Widens one of two ranges about its middle (the horizontal) or at its top (the vertical, so
/// that the block stays at the bottom) until both draw at the same millimetres per pixel in a
/// plotting area of `px` (width, height).
fn equal_scale(x: (f64, f64), z: (f64, f64), px: (f64, f64)) -> ((f64, f64), (f64, f64)) {
    let mm_per_px = ((x.1 - x.0) / px.0).max((z.1 - z.0) / px.1);
    let half = 0.5 * mm_per_px * px.0;
    let mid = 0.5 * (x.0 + x.1);
    ((mid - half, mid + half), (z.0, z.0 + mm_per_px * px.1))
}

/// Monotone-chain convex hull (counter-clockwise).
fn convex_hull(mut p: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    p.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross =
        |o: (f64, f64), a: (f64, f64), b: (f64, f64)| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut lower: Vec<(f64, f64)> = Vec::new();
    for &q in &p {
        while lower.len() >= 2 && cross(lower[lower.len() - 2], lower[lower.len() - 1], q) <= 0.0 {
            lower.pop();
        }
        lower.push(q);
    }
    let mut upper: Vec<(f64, f64)> = Vec::new();
    for &q in p.iter().rev() {
        while upper.len() >= 2 && cross(upper[upper.len() - 2], upper[upper.len() - 1], q) <= 0.0 {
            upper.pop();
        }
        upper.push(q);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_axes_get_one_scale() {
        // 140 mm of height over 400 px: the width widens to 140 mm about its middle.
        let (x, z) = equal_scale((-30.0, 30.0), (-40.0, 100.0), (400.0, 400.0));
        assert!((x.1 - x.0 - 140.0).abs() < 1e-9 && (x.0 + x.1).abs() < 1e-9, "{x:?}");
        assert_eq!(z, (-40.0, 100.0));
        // 200 mm of width over 400 px: the height grows upwards to 100 mm over 200 px.
        let (x, z) = equal_scale((-100.0, 100.0), (0.0, 50.0), (400.0, 200.0));
        assert_eq!(x, (-100.0, 100.0));
        assert!((z.1 - 100.0).abs() < 1e-9 && z.0 == 0.0, "{z:?}");
    }
}
