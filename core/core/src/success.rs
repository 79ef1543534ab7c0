//! The success predicate: insertion depth and pose within tolerance, as in the reference skill.

use crate::spatial::Pose;
use nalgebra::Vector6;
use serde::{Deserialize, Serialize};

/// When a trial counts as a success.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SuccessSpec {
    /// The TCP must reach this depth along the hole axis [m].
    pub depth_m: f64,
    /// Per-axis tolerance of the pose error against the goal (the hole frame moved `depth_m`
    /// along its axis): x, y, z [m], then the rotation vector's x, y, z [rad]. The default is the
    /// reference skill's env_X.
    #[serde(default = "default_tolerance")]
    pub tolerance: [f64; 6],
    /// An extra Rhai condition that must also hold (optional).
    #[serde(default)]
    pub condition: Option<String>,
}

fn default_tolerance() -> [f64; 6] {
    [0.01, 0.01, 0.002, 0.05, 0.05, 0.05]
}

/// Pose error of the TCP against the goal, in the hole frame: (x, y, z [m], rotation vector
/// [rad]); z is positive when the TCP is short of the goal depth.
pub fn goal_error(hole: &Pose, tcp: &Pose, depth_m: f64) -> Vector6<f64> {
    let local = hole.inverse() * tcp;
    let p = local.translation.vector;
    let r = local.rotation.scaled_axis();
    Vector6::new(p.x, p.y, depth_m - p.z, r.x, r.y, r.z)
}

impl SuccessSpec {
    /// Whether the geometric part holds: deep enough, and every other axis within tolerance.
    pub fn reached(&self, hole: &Pose, tcp: &Pose) -> bool {
        let e = goal_error(hole, tcp, self.depth_m);
        // Deeper than the goal is fine: only falling short counts against z.
        e[2] <= self.tolerance[2] && (0..6).filter(|i| *i != 2).all(|i| e[i].abs() <= self.tolerance[i])
    }
}

/// Depth of the TCP along a hole's axis [m].
pub fn depth(hole: &Pose, tcp: &Pose) -> f64 {
    (hole.inverse() * tcp).translation.vector.z
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    #[test]
    fn depth_and_tolerance_in_the_hole_frame() {
        // Hole entry at z = 0.1 with its z pointing down into the table.
        let hole = Pose::from_parts(
            Translation3::new(0.5, 0.0, 0.1),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        );
        let spec = SuccessSpec { depth_m: 0.02, tolerance: default_tolerance(), condition: None };
        let at = |z: f64, dx: f64| Pose::from_parts(Translation3::new(0.5 + dx, 0.0, z), hole.rotation);
        assert!((depth(&hole, &at(0.07, 0.0)) - 0.03).abs() < 1e-12);
        assert!(spec.reached(&hole, &at(0.07, 0.0)));
        assert!(spec.reached(&hole, &at(0.0815, 0.0)));
        assert!(!spec.reached(&hole, &at(0.09, 0.0)));
        assert!(!spec.reached(&hole, &at(0.07, 0.011)));
    }
}
