//! An exact, conservative pre-filter for cylinder-box pairs, installed as MuJoCo's contact
//! filter callback.
//!
//! A round peg in its ring of 48 boxes is within 0.01 mm of every box, so MuJoCo's bounding
//! volumes pass all 48 pairs to the general convex collider on every substep (most of the tick's
//! cost). Most of those pairs are separated by a few micrometres. This filter rejects a pair only
//! when a separating axis proves it: the box's three face normals, against the part of the
//! cylinder that lies within the box's slab along its z axis (a superset of cylinder ∩ box, so
//! the test never rejects touching shapes). With zero contact margin a rejected pair would have
//! produced no contact anyway: the simulation is unchanged, only faster (the `prefilter` test
//! checks traces bit for bit with the filter on and off).
//!
//! A user contact filter replaces MuJoCo's built-in one, so the callback first applies the same
//! contype/conaffinity rule. It is process-global; the parent-child filter of the built-in rule is
//! not reproduced (no scene of this crate needs it: only peg and hole geoms can collide).

use mujoco_rs::mujoco_c::{mjData, mjModel, mjcb_contactfilter, mjtGeom};
use std::os::raw::c_int;
use std::sync::Once;
use std::sync::atomic::{AtomicBool, Ordering};

static INSTALL: Once = Once::new();
static ENABLED: AtomicBool = AtomicBool::new(true);

/// Installs the filter (once per process).
pub fn install() {
    INSTALL.call_once(|| {
        // SAFETY: a single write of a valid function pointer, before any simulation of this
        // crate runs (Once orders it before every later read).
        unsafe {
            mjcb_contactfilter = Some(contact_filter);
        }
    });
}

/// Turns the separating-axis part of the filter on or off (benchmarks and the equivalence test;
/// the contype/conaffinity rule always applies).
pub fn set_enabled(on: bool) {
    ENABLED.store(on, Ordering::SeqCst);
}

/// A cylinder: centre, unit axis, radius, half-length.
#[derive(Clone, Copy, Debug)]
pub struct Cylinder {
    /// Centre.
    pub c: [f64; 3],
    /// Unit axis.
    pub a: [f64; 3],
    /// Radius.
    pub r: f64,
    /// Half-length.
    pub hl: f64,
}

/// An oriented box: centre, unit axes, half-sizes.
#[derive(Clone, Copy, Debug)]
pub struct Obb {
    /// Centre.
    pub b: [f64; 3],
    /// Unit axes.
    pub e: [[f64; 3]; 3],
    /// Half-sizes along the axes.
    pub h: [f64; 3],
}

/// Whether the cylinder and the box are proven apart by more than `eps` along one of the box's
/// axes.
pub fn cylinder_box_separated(cyl: &Cylinder, bx: &Obb, eps: f64) -> bool {
    let Cylinder { c, a, r, hl } = *cyl;
    let Obb { b, e, h } = *bx;
    let dot = |u: [f64; 3], v: [f64; 3]| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
    let d = [c[0] - b[0], c[1] - b[1], c[2] - b[2]];
    // Axis parameters t of the cylinder points that can lie in the box's slab along e[2].
    let az = dot(a, e[2]);
    let cz = dot(d, e[2]);
    let sz = (1.0 - az * az).max(0.0).sqrt();
    let reach = h[2] + r * sz + eps;
    let (mut t0, mut t1) = (-hl, hl);
    if az.abs() < 1e-12 {
        if cz.abs() > reach {
            return true;
        }
    } else {
        let (mut lo, mut hi) = ((-reach - cz) / az, (reach - cz) / az);
        if lo > hi {
            std::mem::swap(&mut lo, &mut hi);
        }
        t0 = t0.max(lo);
        t1 = t1.min(hi);
        if t0 > t1 {
            return true;
        }
    }
    for (ax, hx) in e.iter().zip(h) {
        let ae = dot(a, *ax);
        let ce = dot(d, *ax);
        let se = (1.0 - ae * ae).max(0.0).sqrt();
        let (p0, p1) = (ce + ae * t0, ce + ae * t1);
        let max = p0.max(p1) + r * se;
        let min = p0.min(p1) - r * se;
        if min > hx + eps || max < -hx - eps {
            return true;
        }
    }
    false
}

/// MuJoCo contact filter: nonzero discards the pair.
unsafe extern "C" fn contact_filter(m: *const mjModel, d: *mut mjData, g1: c_int, g2: c_int) -> c_int {
    // SAFETY: MuJoCo passes valid model and data pointers and geom ids below ngeom.
    unsafe {
        let m = &*m;
        let d = &*d;
        let (i1, i2) = (g1 as usize, g2 as usize);
        let (ct1, ca1) = (*m.geom_contype.add(i1), *m.geom_conaffinity.add(i1));
        let (ct2, ca2) = (*m.geom_contype.add(i2), *m.geom_conaffinity.add(i2));
        if (ct1 & ca2) == 0 && (ct2 & ca1) == 0 {
            return 1;
        }
        if !ENABLED.load(Ordering::Relaxed) {
            return 0;
        }
        let (t1, t2) = (*m.geom_type.add(i1), *m.geom_type.add(i2));
        let cyl = mjtGeom::mjGEOM_CYLINDER as c_int;
        let bx = mjtGeom::mjGEOM_BOX as c_int;
        let (gc, gb) = if t1 == cyl && t2 == bx {
            (i1, i2)
        } else if t2 == cyl && t1 == bx {
            (i2, i1)
        } else {
            return 0;
        };
        let pos =
            |g: usize| [*d.geom_xpos.add(3 * g), *d.geom_xpos.add(3 * g + 1), *d.geom_xpos.add(3 * g + 2)];
        // xmat is row-major: local axis j in world = column j.
        let axis = |g: usize, j: usize| {
            [*d.geom_xmat.add(9 * g + j), *d.geom_xmat.add(9 * g + 3 + j), *d.geom_xmat.add(9 * g + 6 + j)]
        };
        let size =
            |g: usize| [*m.geom_size.add(3 * g), *m.geom_size.add(3 * g + 1), *m.geom_size.add(3 * g + 2)];
        let margin = (*m.geom_margin.add(gc)).max(*m.geom_margin.add(gb));
        let cs = size(gc);
        let cylinder = Cylinder { c: pos(gc), a: axis(gc, 2), r: cs[0], hl: cs[1] };
        let bx = Obb { b: pos(gb), e: [axis(gb, 0), axis(gb, 1), axis(gb, 2)], h: size(gb) };
        let separated = cylinder_box_separated(&cylinder, &bx, margin + 1e-9);
        c_int::from(separated)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const I: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

    fn sep(c: [f64; 3], a: [f64; 3], b: [f64; 3], h: [f64; 3]) -> bool {
        cylinder_box_separated(&Cylinder { c, a, r: 0.01, hl: 0.025 }, &Obb { b, e: I, h }, 1e-9)
    }

    #[test]
    fn separating_axis_cases() {
        // A vertical cylinder r = 10 mm next to a box whose face is at x = 10.01 mm: apart.
        let b = [0.01001 + 0.005, 0.0, 0.0];
        let h = [0.005, 0.01, 0.015];
        assert!(sep([0.0; 3], [0.0, 0.0, 1.0], b, h));
        // Moved 0.02 mm towards it: touching, kept.
        assert!(!sep([0.00002, 0.0, 0.0], [0.0, 0.0, 1.0], b, h));
        // Tilted so that its top swings into the box, but that part lies above the box's slab:
        // the tilt within the slab (|z| < 15 mm + r sin) is what counts.
        let th: f64 = 0.0005;
        let a = [th.sin(), 0.0, th.cos()];
        let c = [0.0, 0.0, 0.025]; // centre 25 mm above the box centre: bottom end at z = 0
        assert!(sep(c, a, b, h));
        // Tilted the other way: its bottom end (inside the slab) reaches x = r + 25 mm * th =
        // 10.0125 mm, past the face at 10.01 mm: kept.
        let a2 = [-th.sin(), 0.0, th.cos()];
        assert!(!sep(c, a2, b, h));
        // Far above the box's slab: apart along z.
        assert!(sep([0.0, 0.0, 0.2], [0.0, 0.0, 1.0], b, h));
    }
}
