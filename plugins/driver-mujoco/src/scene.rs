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
}

/// Boxes making up the hole block (walls, then the bottom plate), in the hole frame.
pub fn hole_boxes(obj: &ObjectSpec) -> Vec<HoleBox> {
    let g = 0.5 * obj.clearance_m;
    let depth = obj.hole_depth_m;
    let mut out = Vec::new();
    match &obj.profile {
        Profile::Box { size_x_m, size_y_m } => {
            let r = [-0.5 * size_x_m, -0.5 * size_y_m, 0.5 * size_x_m, 0.5 * size_y_m];
            rect_union_walls(&[r], g, obj.wall_m, depth, &mut out);
        }
        Profile::Key { rects } => rect_union_walls(rects, g, obj.wall_m, depth, &mut out),
        Profile::Cylinder { diameter_m, ring_segments } => {
            polygon_walls(*ring_segments, 0.5 * diameter_m + g, obj.wall_m, depth, 0.0, &mut out);
        }
        Profile::Prism { sides, side_m } => {
            polygon_walls(*sides, apothem(*sides, *side_m) + g, obj.wall_m, depth, 0.0, &mut out);
        }
    }
    let w = block_half_width(obj);
    out.push(HoleBox {
        pos: [0.0, 0.0, depth + 0.5 * BOTTOM_THICKNESS],
        half: [w, w, 0.5 * BOTTOM_THICKNESS],
        yaw: 0.0,
    });
    out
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
        out.push(HoleBox {
            pos: [rc * th.cos(), rc * th.sin(), 0.5 * depth],
            half: [0.5 * wall, half_len, 0.5 * depth],
            yaw: th,
        });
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
    out.push(HoleBox {
        pos: [0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * depth],
        half: [0.5 * (x1 - x0), 0.5 * (y1 - y0), 0.5 * depth],
        yaw: 0.0,
    });
}

fn quat_str(q: &UnitQuaternion<f64>) -> String {
    format!("{} {} {} {}", q.w, q.i, q.j, q.k)
}

fn v3(v: &[f64; 3]) -> String {
    format!("{} {} {}", v[0], v[1], v[2])
}

/// Writes the scene's MJCF. The hole body starts at `hole` (the driver moves it per trial); a
/// keyframe `start` holds `start_q` when given.
pub fn scene_xml(obj: &ObjectSpec, hole: &Pose, start_q: Option<&[f64; 7]>) -> String {
    let mut x = String::new();
    let f = obj.friction;
    let multiccd = matches!(obj.profile, Profile::Cylinder { .. } | Profile::Prism { .. });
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
    if let Profile::Prism { sides, side_m } = &obj.profile {
        let mut verts = String::new();
        for z in [0.5 * l, -0.5 * l] {
            for v in prism_vertices(*sides, *side_m, 0.0) {
                let _ = write!(verts, "{} {} {}  ", v[0], v[1], z);
            }
        }
        let _ = writeln!(x, "  <asset><mesh name=\"peg_prism\" vertex=\"{}\"/></asset>", verts.trim_end());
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
        let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), b.yaw);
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
        let _ = writeln!(
            x,
            "{indent}<joint name=\"joint{}\" type=\"hinge\" axis=\"0 0 1\" range=\"{} {}\" damping=\"{}\" armature=\"{}\"/>",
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
    match &obj.profile {
        Profile::Box { size_x_m, size_y_m } => {
            let _ = writeln!(
                x,
                "{indent}<geom name=\"peg0\" class=\"peg\" type=\"box\" pos=\"0 0 {}\" size=\"{} {} {}\"/>",
                -0.5 * l,
                0.5 * size_x_m,
                0.5 * size_y_m,
                0.5 * l
            );
        }
        Profile::Cylinder { diameter_m, .. } => {
            let _ = writeln!(
                x,
                "{indent}<geom name=\"peg0\" class=\"peg\" type=\"cylinder\" pos=\"0 0 {}\" size=\"{} {}\"/>",
                -0.5 * l,
                0.5 * diameter_m,
                0.5 * l
            );
        }
        Profile::Prism { .. } => {
            let _ = writeln!(
                x,
                "{indent}<geom name=\"peg0\" class=\"peg\" type=\"mesh\" mesh=\"peg_prism\" pos=\"0 0 {}\"/>",
                -0.5 * l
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
