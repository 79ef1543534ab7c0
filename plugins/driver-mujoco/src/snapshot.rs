//! Side-view pictures of a trial (PNG): the peg's outline over a section of the hole block, in
//! the hole's x-z and y-z planes. MuJoCo's offscreen renderer needs an OpenGL context, which these
//! headless machines lack, so the view is drawn with plotters.
//!
//! Text uses DejaVu Sans read at run time from the system (`/usr/share/fonts/truetype/dejavu/`),
//! when present; without it the picture has no text.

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

/// Registers a system font once; whether text can be drawn.
fn font_ready() -> bool {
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
    let mut builder = ChartBuilder::on(area);
    builder.margin(10);
    if text {
        builder
            .caption(if axis == 0 { "x-z section (mm)" } else { "y-z section (mm)" }, ("sans-serif", 16))
            .x_label_area_size(30)
            .y_label_area_size(40);
    }
    let mut chart = builder
        .build_cartesian_2d(-w * 1.1..w * 1.1, -(depth + BOTTOM_THICKNESS * 1e3 + 3.0)..top)
        .map_err(|e| e.to_string())?;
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
