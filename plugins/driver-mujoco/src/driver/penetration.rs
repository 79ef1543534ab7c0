//! Geometric penetration checks, independent of the engine: how deep the peg lies inside the
//! hole's walls or bottom, from the peg and hole poses alone (tests of the contact model).

use super::MujocoDriver;
use crate::object::ObjectSpec;
use nalgebra::Point3;
use tacdiff_core::spatial::Pose;

impl MujocoDriver {
    /// Geometric wall penetration [m], independent of the engine: how deep any part of the peg's
    /// side within the hole's depth lies inside the hole's walls (or under the top surface around
    /// the hole), from the peg and hole poses.
    pub fn wall_penetration(&self) -> f64 {
        wall_penetration(&self.object, &self.peg_in_hole())
    }

    /// Penetration of the peg's tip into the hole's bottom [m].
    pub fn bottom_penetration(&self) -> f64 {
        let t = self.peg_in_hole();
        let mut worst: f64 = 0.0;
        for s in self.object.profile_samples() {
            let p = t * Point3::new(s[0], s[1], 0.0);
            if self.object.outside_hole(p.x, p.y) == 0.0 {
                worst = worst.max(p.z - self.object.hole_depth_m);
            }
        }
        worst
    }
}

/// Geometric wall penetration of a peg at `peg` (pose in the hole frame) [m]: for points on the
/// peg's side (generator lines through the profile's boundary samples) between the entry and the
/// bottom, the depth inside the solid: min(lateral distance to the hole region, depth below the
/// top surface).
pub fn wall_penetration(object: &ObjectSpec, peg: &Pose) -> f64 {
    let depth = object.hole_depth_m;
    let mut worst: f64 = 0.0;
    for s in object.profile_samples() {
        let a = peg * Point3::new(s[0], s[1], 0.0);
        let b = peg * Point3::new(s[0], s[1], -object.length_m);
        // Clip the segment a-b to z in [0, depth].
        let (za, zb) = (a.z, b.z);
        let (lo, hi) = (za.min(zb), za.max(zb));
        if hi <= 0.0 || lo >= depth {
            continue;
        }
        let t_of = |z: f64| if (zb - za).abs() < 1e-15 { 0.0 } else { (z - za) / (zb - za) };
        let (mut t0, mut t1) = (t_of(lo.max(0.0)), t_of(hi.min(depth)));
        if t0 > t1 {
            std::mem::swap(&mut t0, &mut t1);
        }
        const N: usize = 8;
        for k in 0..=N {
            let t = t0 + (t1 - t0) * k as f64 / N as f64;
            let p = a + (b - a) * t;
            if p.z <= 0.0 || p.z > depth {
                continue;
            }
            let lateral = object.outside_hole(p.x, p.y);
            worst = worst.max(lateral.min(p.z));
        }
    }
    worst
}
