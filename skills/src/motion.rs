//! Shared pieces: frames, stiffness, a trapezoidal straight-line profile.

use tacdiff_core::command::{Command, FeedForward};
use tacdiff_core::nalgebra::{Translation3, UnitQuaternion, Vector3};
use tacdiff_core::spatial::{Pose, Twist, Wrench, damping_for, diagonal6};

/// Sets K and D (D = 2 zeta sqrt(K)) from a stiffness and a damping ratio ([`crate::impedance`]).
pub fn set_impedance(cmd: &mut Command, stiffness: &[f64; 6], damping_ratio: f64) {
    cmd.stiffness = diagonal6(stiffness);
    cmd.damping = damping_for(&cmd.stiffness, damping_ratio);
}

/// Raises the damping to at least `translational` [N s/m] on x, y, z and `rotational`
/// [Nm s/rad] about them: an axis with (near) zero stiffness gets D = 2 zeta sqrt(K) = 0 and
/// would bounce.
pub fn floor_damping(cmd: &mut Command, translational: f64, rotational: f64) {
    for i in 0..6 {
        let floor = if i < 3 { translational } else { rotational };
        if cmd.damping[(i, i)] < floor {
            cmd.damping[(i, i)] = floor;
        }
    }
}

/// The pose `offset` [m] from the hole frame's origin, expressed in the hole frame, with the
/// hole's orientation (the TCP aligned with the hole axis).
pub fn in_hole(hole: &Pose, offset: Vector3<f64>) -> Pose {
    *hole * Translation3::from(offset)
}

/// Direction of the hole axis in the base frame.
pub fn hole_axis(hole: &Pose) -> Vector3<f64> {
    hole.rotation * Vector3::z()
}

/// A command at `pose` with no motion and a direct feed-forward wrench.
pub fn still(cmd: &mut Command, pose: Pose, wrench: Wrench) {
    cmd.pose = pose;
    cmd.twist = Twist::zeros();
    cmd.acceleration = Twist::zeros();
    cmd.feed_forward = FeedForward::Wrench(wrench);
}

/// Position along a straight line under speed and acceleration limits (trapezoid, or triangle
/// when the line is short): distance covered and speed at time `t` [s].
pub fn trapezoid(length: f64, v_max: f64, a_max: f64, t: f64) -> (f64, f64) {
    if length <= 0.0 {
        return (0.0, 0.0);
    }
    let t_acc = v_max / a_max;
    let d_acc = 0.5 * a_max * t_acc * t_acc;
    let (t_acc, v_peak, d_acc) = if 2.0 * d_acc > length {
        let t = (length / a_max).sqrt();
        (t, a_max * t, 0.5 * length)
    } else {
        (t_acc, v_max, d_acc)
    };
    let t_cruise = (length - 2.0 * d_acc) / v_peak;
    let total = 2.0 * t_acc + t_cruise;
    if t <= 0.0 {
        (0.0, 0.0)
    } else if t < t_acc {
        (0.5 * a_max * t * t, a_max * t)
    } else if t < t_acc + t_cruise {
        (d_acc + v_peak * (t - t_acc), v_peak)
    } else if t < total {
        let r = total - t;
        (length - 0.5 * a_max * r * r, a_max * r)
    } else {
        (length, 0.0)
    }
}

/// Interpolates rotation from `a` to `b` by fraction `s` in [0, 1].
pub fn slerp(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>, s: f64) -> UnitQuaternion<f64> {
    a.try_slerp(b, s.clamp(0.0, 1.0), 1e-9).unwrap_or(*b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_reaches_the_end_within_limits() {
        let (len, v, a) = (0.1, 0.1, 0.5);
        let mut last = 0.0;
        for k in 0..3000 {
            let (d, s) = trapezoid(len, v, a, k as f64 * 1e-3);
            assert!(d >= last - 1e-12 && s <= v + 1e-12);
            last = d;
        }
        assert!((last - len).abs() < 1e-12);
        // Short line: triangle profile never reaches v_max.
        let (_, s) = trapezoid(0.001, 0.1, 0.5, 0.0447);
        assert!(s < 0.1);
    }
}
