//! The scene's geometry: the hole block's boxes and the chamfered peg tip, with the contact
//! settings; its MJCF is written by `mjcf` (re-exported here).

use crate::object::{ObjectSpec, Profile, apothem, prism_vertices};
use nalgebra::{UnitQuaternion, Vector3};
use std::f64::consts::PI;
use std::fmt::Write;

mod mjcf;
pub use mjcf::{GRASP_YAW_JOINT, GRIP_BODY, SceneOptions, scene_xml, scene_xml_with};

/// Simulation timestep [s] (4 substeps per 1 ms control tick).
pub const TIMESTEP: f64 = 0.00025;
/// Substeps per control tick.
pub const SUBSTEPS: usize = 4;
/// Contact solver reference (time constant, damping ratio).
pub const SOLREF: &str = "0.0005 1";
/// Contact impedance.
pub const SOLIMP: &str = "0.99 0.999 0.0001";
/// Convex-collision tolerance [m]. MuJoCo's default (1e-6) is a tenth of the 0.01 mm radial gap
/// of Cyl-S: with it a cylinder rattling in its ring of boxes was seen to slip 3 mm into a wall
/// (then a kN blow-up); 1e-9 and below held in every case tried.
pub const CCD_TOLERANCE: f64 = 1e-10;
/// Thickness of the hole block's bottom plate [m].
pub const BOTTOM_THICKNESS: f64 = 0.01;

/// Names of the scene's bodies the driver looks up.
pub mod names {
    /// The peg (its frame is the TCP frame).
    pub const PEG: &str = "peg";
    /// The mocap body carrying the hole block (its frame is the hole frame).
    pub const HOLE: &str = "hole";
}

/// One box of the hole block in the hole frame: centre, half-sizes, rotation about z [rad].
#[derive(Clone, Copy, Debug)]
pub struct HoleBox {
    /// Centre (x, y, z) [m].
    pub pos: [f64; 3],
    /// Half-sizes [m].
    pub half: [f64; 3],
    /// Rotation about the hole's z [rad].
    pub yaw: f64,
    /// Then a rotation about the box's own y axis [rad] (the 45-degree bevels of a chamfer).
    pub tilt: f64,
}

impl HoleBox {
    fn flat(pos: [f64; 3], half: [f64; 3], yaw: f64) -> Self {
        Self { pos, half, yaw, tilt: 0.0 }
    }

    /// The box's orientation in the hole frame.
    pub fn rotation(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.yaw)
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), self.tilt)
    }
}

/// Boxes making up the hole block (walls, then the bottom plate), in the hole frame.
pub fn hole_boxes(obj: &ObjectSpec) -> Vec<HoleBox> {
    let g = 0.5 * obj.clearance_m;
    let depth = obj.hole_depth_m;
    let c = obj.hole_chamfer_m;
    let mut out = Vec::new();
    match &obj.profile {
        Profile::Box { size_x_m, size_y_m } => {
            // A chamfer of leg c: the full-depth walls start c further out, a strip of width c
            // continues the hole's wall below depth c, and a 45-degree bevel per side closes the
            // gap (the bevels of two sides meet in a mitre at the corners).
            let (hx, hy) = (0.5 * size_x_m + g, 0.5 * size_y_m + g);
            let r = [-0.5 * size_x_m - c, -0.5 * size_y_m - c, 0.5 * size_x_m + c, 0.5 * size_y_m + c];
            rect_union_walls(&[r], g, obj.wall_m, depth, &mut out);
            if c > 0.0 {
                for (yaw, h, len) in
                    [(0.0, hx, hy + c), (0.5 * PI, hy, hx + c), (PI, hx, hy + c), (1.5 * PI, hy, hx + c)]
                {
                    chamfer_side(yaw, h, len, c, depth, &mut out);
                }
            }
        }
        Profile::Key { rects } => rect_union_walls(rects, g, obj.wall_m, depth, &mut out),
        Profile::Cylinder { diameter_m, ring_segments } => {
            polygon_hole(*ring_segments, 0.5 * diameter_m + g, obj.wall_m, depth, c, &mut out);
        }
        Profile::Prism { sides, side_m } => {
            polygon_hole(*sides, apothem(*sides, *side_m) + g, obj.wall_m, depth, c, &mut out);
        }
    }
    let w = block_half_width(obj);
    out.push(HoleBox::flat([0.0, 0.0, depth + 0.5 * BOTTOM_THICKNESS], [w, w, 0.5 * BOTTOM_THICKNESS], 0.0));
    out
}

/// A convex polygon hole of inner apothem `a` with an entry chamfer of leg `c` (0: sharp).
fn polygon_hole(sides: u32, a: f64, wall: f64, depth: f64, c: f64, out: &mut Vec<HoleBox>) {
    polygon_walls(sides, a + c, wall, depth, 0.0, out);
    if c > 0.0 {
        let len = (a + 2.0 * c) * (PI / sides as f64).tan();
        for k in 0..sides {
            chamfer_side(2.0 * PI * k as f64 / sides as f64, a, len, c, depth, out);
        }
    }
}

/// The chamfered edge of one side of a hole whose inner face lies `h` out along the direction
/// `yaw`: a strip of width `c` below depth `c`, and a bevel box whose inner face is the 45-degree
/// chamfer plane from (h, depth c) to (h + c, 0); `half_len` along the side. Every box lies in
/// the chamfered solid, so overlaps with neighbours add no material.
fn chamfer_side(yaw: f64, h: f64, half_len: f64, c: f64, depth: f64, out: &mut Vec<HoleBox>) {
    let (cs, sn) = (yaw.cos(), yaw.sin());
    let at = |d: f64, z: f64| [d * cs, d * sn, z];
    out.push(HoleBox::flat(at(h + 0.5 * c, 0.5 * (c + depth)), [0.5 * c, half_len, 0.5 * (depth - c)], yaw));
    let s2 = std::f64::consts::SQRT_2;
    out.push(HoleBox {
        pos: at(h + 0.75 * c, 0.75 * c),
        half: [c / s2, half_len, 0.5 * c / s2],
        yaw,
        tilt: 0.25 * PI,
    });
}

/// Half-width of the square footprint of the hole block [m].
pub fn block_half_width(obj: &ObjectSpec) -> f64 {
    obj.outer_radius() + 0.5 * obj.clearance_m + obj.wall_m
}

/// Walls of a convex regular polygon hole of inner apothem `a` (a ring of thin boxes; for a
/// circle the ring approximates it from outside: its inscribed circle is the hole).
fn polygon_walls(sides: u32, a: f64, wall: f64, depth: f64, phase: f64, out: &mut Vec<HoleBox>) {
    let n = sides as f64;
    // Long enough that neighbours overlap outside the hole: no wedge gaps in the top surface.
    let half_len = (a + wall) * (PI / n).tan();
    for k in 0..sides {
        let th = phase + 2.0 * PI * k as f64 / n;
        let rc = a + 0.5 * wall;
        out.push(HoleBox::flat(
            [rc * th.cos(), rc * th.sin(), 0.5 * depth],
            [0.5 * wall, half_len, 0.5 * depth],
            th,
        ));
    }
}

/// Walls around a union of rectangles grown by `g`: the square block minus the hole, cut into a
/// grid along every rectangle edge and merged into row runs.
fn rect_union_walls(rects: &[[f64; 4]], g: f64, wall: f64, depth: f64, out: &mut Vec<HoleBox>) {
    let grown: Vec<[f64; 4]> = rects.iter().map(|r| [r[0] - g, r[1] - g, r[2] + g, r[3] + g]).collect();
    let reach = grown.iter().flat_map(|r| r.iter().copied()).fold(0.0_f64, |m, v| m.max(v.abs()));
    let w = reach + wall;
    let mut xs: Vec<f64> = vec![-w, w];
    let mut ys: Vec<f64> = vec![-w, w];
    for r in &grown {
        xs.extend_from_slice(&[r[0], r[2]]);
        ys.extend_from_slice(&[r[1], r[3]]);
    }
    let sort_dedup = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    };
    sort_dedup(&mut xs);
    sort_dedup(&mut ys);
    let inside = |x: f64, y: f64| grown.iter().any(|r| x > r[0] && x < r[2] && y > r[1] && y < r[3]);
    for j in 0..ys.len() - 1 {
        let (y0, y1) = (ys[j], ys[j + 1]);
        let yc = 0.5 * (y0 + y1);
        let mut run_start: Option<f64> = None;
        for i in 0..xs.len() - 1 {
            let xc = 0.5 * (xs[i] + xs[i + 1]);
            let solid = !inside(xc, yc);
            match (solid, run_start) {
                (true, None) => run_start = Some(xs[i]),
                (false, Some(x0)) => {
                    push_rect(out, x0, y0, xs[i], y1, depth);
                    run_start = None;
                }
                _ => {}
            }
        }
        if let Some(x0) = run_start {
            push_rect(out, x0, y0, xs[xs.len() - 1], y1, depth);
        }
    }
}

fn push_rect(out: &mut Vec<HoleBox>, x0: f64, y0: f64, x1: f64, y1: f64, depth: f64) {
    out.push(HoleBox::flat(
        [0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * depth],
        [0.5 * (x1 - x0), 0.5 * (y1 - y0), 0.5 * depth],
        0.0,
    ));
}

/// Segments of the polygon that stands in for a round peg's chamfered tip (inscribed: it never
/// reaches beyond the cylinder).
pub const TIP_SEGMENTS: usize = 64;

/// A chamfered peg tip: the convex frustum between the full profile at z = -c and the profile
/// shrunk by c at z = 0 (peg frame), as MJCF mesh vertices about its centroid.
pub struct PegTip {
    /// Vertices (x y z, space-separated) relative to the centroid.
    pub vertices: String,
    /// The centroid's z in the peg frame [m] (the mesh geom's position).
    pub centroid_z: f64,
}

/// The chamfered tip of the object's peg, `None` when its edges are sharp.
pub fn peg_tip(obj: &ObjectSpec) -> Option<PegTip> {
    let c = obj.peg_chamfer_m;
    if c <= 0.0 {
        return None;
    }
    // The profile shrunk by `inset` (a polygon; a circle as an inscribed polygon).
    let ring = |inset: f64| -> Vec<[f64; 2]> {
        match &obj.profile {
            Profile::Box { size_x_m, size_y_m } => {
                let (hx, hy) = (0.5 * size_x_m - inset, 0.5 * size_y_m - inset);
                vec![[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]]
            }
            Profile::Cylinder { diameter_m, .. } => {
                let r = 0.5 * diameter_m - inset;
                (0..TIP_SEGMENTS)
                    .map(|k| 2.0 * PI * k as f64 / TIP_SEGMENTS as f64)
                    .map(|a| [r * a.cos(), r * a.sin()])
                    .collect()
            }
            Profile::Prism { sides, side_m } => prism_vertices(*sides, *side_m, -inset),
            Profile::Key { .. } => Vec::new(),
        }
    };
    let area = |p: &[[f64; 2]]| {
        let n = p.len();
        0.5 * (0..n).map(|i| p[i][0] * p[(i + 1) % n][1] - p[(i + 1) % n][0] * p[i][1]).sum::<f64>().abs()
    };
    let (top, bottom) = (ring(0.0), ring(c));
    if top.is_empty() {
        return None;
    }
    // Cross-section area is quadratic in z, so Simpson's rule gives the centroid exactly.
    let (a0, am, a1) = (area(&top), area(&ring(0.5 * c)), area(&bottom));
    let volume = c / 6.0 * (a0 + 4.0 * am + a1);
    let centroid_z = c / 6.0 * (-c * a0 - 2.0 * c * am) / volume;
    let mut vertices = String::new();
    for (ring, z) in [(&top, -c), (&bottom, 0.0)] {
        for v in ring.iter() {
            let _ = write!(vertices, "{} {} {}  ", v[0], v[1], z - centroid_z);
        }
    }
    Some(PegTip { vertices: vertices.trim_end().to_string(), centroid_z })
}
