//! MJCF generation: the Panda with the Franka Hand holding the peg, and the hole block.

use crate::object::{ObjectSpec, Profile, apothem, prism_vertices};
use crate::panda;
use nalgebra::{UnitQuaternion, Vector3};
use std::f64::consts::PI;
use std::fmt::Write;
use tacdiff_core::spatial::Pose;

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

fn quat_str(q: &UnitQuaternion<f64>) -> String {
    format!("{} {} {} {}", q.w, q.i, q.j, q.k)
}

fn v3(v: &[f64; 3]) -> String {
    format!("{} {} {}", v[0], v[1], v[2])
}

/// Driver-level physics of the scene beyond the object file (defaults: the original physics).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SceneOptions {
    /// Scale on the Panda's identified Coulomb joint friction [`panda::COULOMB`] (0: none).
    pub joint_friction_scale: f64,
}

/// Writes the scene's MJCF with the default options ([`scene_xml_with`]).
pub fn scene_xml(obj: &ObjectSpec, hole: &Pose, start_q: Option<&[f64; 7]>) -> String {
    scene_xml_with(obj, hole, start_q, &SceneOptions::default())
}

/// Writes the scene's MJCF. The hole body starts at `hole` (the driver moves it per trial); a
/// keyframe `start` holds `start_q` when given.
pub fn scene_xml_with(
    obj: &ObjectSpec,
    hole: &Pose,
    start_q: Option<&[f64; 7]>,
    opts: &SceneOptions,
) -> String {
    let mut x = String::new();
    let f = obj.friction;
    // Round and mesh pegs (the prism, a chamfered tip) need multi-point CCD.
    let multiccd =
        matches!(obj.profile, Profile::Cylinder { .. } | Profile::Prism { .. }) || obj.peg_chamfer_m > 0.0;
    let _ = writeln!(x, "<mujoco model=\"tacdiff-panda-{}\">", xml_escape(&obj.name));
    let _ = writeln!(
        x,
        "  <!-- Generated by tacdiff-driver-mujoco from the object file '{}'. -->",
        xml_escape(&obj.name)
    );
    let _ = writeln!(x, "  <compiler angle=\"radian\" autolimits=\"true\"/>");
    let _ = writeln!(
        x,
        "  <option timestep=\"{TIMESTEP}\" cone=\"elliptic\" gravity=\"0 0 -9.81\" integrator=\"Euler\" ccd_tolerance=\"{CCD_TOLERANCE}\">\n    <flag multiccd=\"{}\"/>\n  </option>",
        if multiccd { "enable" } else { "disable" }
    );
    let _ = writeln!(x, "  <visual><global offwidth=\"640\" offheight=\"480\"/></visual>");
    let _ = writeln!(x, "  <default>");
    let _ = writeln!(x, "    <geom contype=\"0\" conaffinity=\"0\" rgba=\"0.85 0.85 0.88 1\"/>");
    let _ = writeln!(
        x,
        "    <default class=\"hole\"><geom type=\"box\" contype=\"0\" conaffinity=\"1\" condim=\"3\" friction=\"{f} 0.005 0.0001\" solref=\"{SOLREF}\" solimp=\"{SOLIMP}\" margin=\"0\" rgba=\"0.45 0.5 0.6 1\"/></default>"
    );
    let _ = writeln!(
        x,
        "    <default class=\"peg\"><geom contype=\"1\" conaffinity=\"0\" condim=\"3\" friction=\"{f} 0.005 0.0001\" solref=\"{SOLREF}\" solimp=\"{SOLIMP}\" margin=\"0\" density=\"{}\" rgba=\"0.9 0.55 0.2 1\"/></default>",
        obj.density_kg_m3
    );
    let _ = writeln!(x, "  </default>");

    let l = obj.length_m;
    let c = obj.peg_chamfer_m;
    let tip_mesh = peg_tip(obj);
    let mut assets = String::new();
    if let Profile::Prism { sides, side_m } = &obj.profile {
        // The prism's straight part ends where the chamfer begins.
        let half = 0.5 * (l - c);
        let mut verts = String::new();
        for z in [half, -half] {
            for v in prism_vertices(*sides, *side_m, 0.0) {
                let _ = write!(verts, "{} {} {}  ", v[0], v[1], z);
            }
        }
        let _ = writeln!(assets, "    <mesh name=\"peg_prism\" vertex=\"{}\"/>", verts.trim_end());
    }
    if let Some(t) = &tip_mesh {
        let _ = writeln!(assets, "    <mesh name=\"peg_tip\" vertex=\"{}\"/>", t.vertices);
    }
    if !assets.is_empty() {
        let _ = writeln!(x, "  <asset>\n{assets}  </asset>");
    }

    let _ = writeln!(x, "  <worldbody>");
    let _ = writeln!(x, "    <light pos=\"0.5 -0.6 1.5\" dir=\"-0.2 0.5 -1\" directional=\"true\"/>");
    let _ = writeln!(
        x,
        "    <geom name=\"floor\" type=\"plane\" size=\"1.5 1.5 0.01\" rgba=\"0.75 0.75 0.75 1\"/>"
    );

    // Hole block on a mocap body: its frame is the hole frame (z into the hole).
    let ht = hole.translation.vector;
    let _ = writeln!(
        x,
        "    <body name=\"{}\" mocap=\"true\" pos=\"{} {} {}\" quat=\"{}\">",
        names::HOLE,
        ht.x,
        ht.y,
        ht.z,
        quat_str(&hole.rotation)
    );
    for (i, b) in hole_boxes(obj).iter().enumerate() {
        let q = b.rotation();
        let _ = writeln!(
            x,
            "      <geom name=\"hole{i}\" class=\"hole\" pos=\"{}\" size=\"{}\" quat=\"{}\"/>",
            v3(&b.pos),
            v3(&b.half),
            quat_str(&q)
        );
    }
    let _ = writeln!(x, "      <site name=\"hole_frame\" size=\"0.002\" rgba=\"0 1 0 1\"/>");
    let _ = writeln!(x, "    </body>");

    // The arm: body i at the fixed part of modified-DH row i, joint about its z.
    let mut indent = String::from("    ");
    for i in 0..7 {
        let (a, d, alpha) = panda::DH[i];
        let pos = [a, -d * alpha.sin(), d * alpha.cos()];
        let q = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), alpha);
        let _ = writeln!(
            x,
            "{indent}<body name=\"link{}\" pos=\"{}\" quat=\"{}\">",
            i + 1,
            v3(&pos),
            quat_str(&q)
        );
        indent.push_str("  ");
        let c = panda::COM[i];
        let m = panda::MASS[i];
        let it = panda::INERTIA[i];
        let _ = writeln!(
            x,
            "{indent}<inertial pos=\"{}\" mass=\"{m}\" fullinertia=\"{} {} {} {} {} {}\"/>",
            v3(&c),
            it[0],
            it[1],
            it[2],
            it[3],
            it[4],
            it[5]
        );
        let friction = if opts.joint_friction_scale > 0.0 {
            format!(" frictionloss=\"{}\"", opts.joint_friction_scale * panda::COULOMB[i])
        } else {
            String::new()
        };
        let _ = writeln!(
            x,
            "{indent}<joint name=\"joint{}\" type=\"hinge\" axis=\"0 0 1\" range=\"{} {}\" damping=\"{}\" armature=\"{}\"{friction}/>",
            i + 1,
            panda::Q_MIN[i],
            panda::Q_MAX[i],
            panda::DAMPING[i],
            panda::ARMATURE[i]
        );
        // Visual capsule towards the next joint (or the flange), for viewers and pictures.
        let next = if i < 6 {
            let (a2, d2, al2) = panda::DH[i + 1];
            [a2, -d2 * al2.sin(), d2 * al2.cos()]
        } else {
            [0.0, 0.0, panda::FLANGE_D]
        };
        if next.iter().map(|v| v * v).sum::<f64>() > 1e-8 {
            let _ = writeln!(
                x,
                "{indent}<geom type=\"capsule\" fromto=\"0 0 0 {}\" size=\"0.045\" group=\"1\"/>",
                v3(&next)
            );
        } else {
            let _ = writeln!(x, "{indent}<geom type=\"sphere\" size=\"0.05\" group=\"1\"/>");
        }
    }
    // Franka Hand at the flange, rotated about z; the peg's tip (the TCP) below its fingertips.
    let hq = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), panda::HAND_YAW);
    let _ = writeln!(
        x,
        "{indent}<body name=\"hand\" pos=\"0 0 {}\" quat=\"{}\">",
        panda::FLANGE_D,
        quat_str(&hq)
    );
    indent.push_str("  ");
    let hi = panda::HAND_INERTIA;
    let _ = writeln!(
        x,
        "{indent}<inertial pos=\"{}\" mass=\"{}\" diaginertia=\"{} {} {}\"/>",
        v3(&panda::HAND_COM),
        panda::HAND_MASS,
        hi[0],
        hi[1],
        hi[2]
    );
    let _ = writeln!(x, "{indent}<geom type=\"box\" pos=\"0 0 0.06\" size=\"0.03 0.1 0.025\" group=\"1\"/>");
    for s in [-1.0, 1.0] {
        let _ = writeln!(
            x,
            "{indent}<geom type=\"box\" pos=\"0 {} {}\" size=\"0.01 0.01 0.022\" group=\"1\"/>",
            s * (0.5 * obj.min_width() + 0.01),
            panda::HAND_TCP_D - 0.015
        );
    }
    let tip = panda::HAND_TCP_D + l - obj.grasp_depth_m;
    let _ = writeln!(x, "{indent}<body name=\"{}\" pos=\"0 0 {tip}\">", names::PEG);
    indent.push_str("  ");
    // The straight part spans z in [-l, -c]; a chamfered tip (a convex frustum) fills [-c, 0].
    let (zc, hl) = (-0.5 * (l + c), 0.5 * (l - c));
    match &obj.profile {
        Profile::Box { size_x_m, size_y_m } => {
            let _ = writeln!(
                x,
                "{indent}<geom name=\"peg0\" class=\"peg\" type=\"box\" pos=\"0 0 {zc}\" size=\"{} {} {hl}\"/>",
                0.5 * size_x_m,
                0.5 * size_y_m,
            );
        }
        Profile::Cylinder { diameter_m, .. } => {
            let _ = writeln!(
                x,
                "{indent}<geom name=\"peg0\" class=\"peg\" type=\"cylinder\" pos=\"0 0 {zc}\" size=\"{} {hl}\"/>",
                0.5 * diameter_m,
            );
        }
        Profile::Prism { .. } => {
            let _ = writeln!(
                x,
                "{indent}<geom name=\"peg0\" class=\"peg\" type=\"mesh\" mesh=\"peg_prism\" pos=\"0 0 {zc}\"/>"
            );
        }
        Profile::Key { rects } => {
            for (i, r) in rects.iter().enumerate() {
                let _ = writeln!(
                    x,
                    "{indent}<geom name=\"peg{i}\" class=\"peg\" type=\"box\" pos=\"{} {} {}\" size=\"{} {} {}\"/>",
                    0.5 * (r[0] + r[2]),
                    0.5 * (r[1] + r[3]),
                    -0.5 * l,
                    0.5 * (r[2] - r[0]),
                    0.5 * (r[3] - r[1]),
                    0.5 * l
                );
            }
        }
    }
    if let Some(t) = &tip_mesh {
        let _ = writeln!(
            x,
            "{indent}<geom name=\"peg_tip\" class=\"peg\" type=\"mesh\" mesh=\"peg_tip\" pos=\"0 0 {}\"/>",
            t.centroid_z
        );
    }
    let _ = writeln!(x, "{indent}<site name=\"tcp\" size=\"0.002\" rgba=\"1 0 0 1\"/>");
    // Close peg, hand, links 7..1.
    for _ in 0..9 {
        indent.truncate(indent.len() - 2);
        let _ = writeln!(x, "{indent}</body>");
    }
    let _ = writeln!(x, "  </worldbody>");
    if let Some(q) = start_q {
        let qs: Vec<String> = q.iter().map(|v| v.to_string()).collect();
        let _ = writeln!(
            x,
            "  <keyframe><key name=\"start\" qpos=\"{}\" mpos=\"{} {} {}\" mquat=\"{}\"/></keyframe>",
            qs.join(" "),
            ht.x,
            ht.y,
            ht.z,
            quat_str(&hole.rotation)
        );
    }
    let _ = writeln!(x, "</mujoco>");
    x
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace("--", "- -")
}
