//! How much Cartesian damping a control loop with command delay can carry.
//!
//! A robot that applies the torque computed from state k only from tick k + n (n = 1 on the
//! Franka: the FCI applies a command in the cycle after the state it answers) damps each axis
//! against an n-ticks-old velocity: v[k+1] = v[k] - a v[k-n], with the per-tick gain
//! a = D dt / m (D the damping, m the inertia the axis moves, dt the period). Its roots stay
//! inside the unit circle only for a < 2 sin(pi / (2 (2n + 1))): 2 without delay, 1 with one
//! tick, 0.62 with two. Past that bound the axis oscillates and grows from the first ticks,
//! however "overdamped" the continuous-time design is.
//!
//! The executor therefore caps each diagonal damping entry, in the frame it is given in, at
//! half the bound of the driver's delay: a <= sin(pi / (2 (2n + 1))), which for n = 1 (a = 0.5)
//! also stays stable with a second tick of jitter (bound 0.62). The inertia is the operational
//! space's effective inertia along that axis, 1 / (u^T J M^-1 J^T u), the smallest the axis can
//! present, so the cap errs towards less damping when the model leaves inertia out (a robot's
//! reflected rotor inertia).

use crate::robot::RobotModel;
use crate::spatial::Damping;
use nalgebra::{Matrix3, Matrix6, Vector6};

/// The largest stable per-tick damping gain D dt / m of a loop whose commands act `delay_ticks`
/// ticks after the state they answer: 2 sin(pi / (2 (2n + 1))).
pub fn stability_bound(delay_ticks: u32) -> f64 {
    let n = f64::from(delay_ticks);
    2.0 * (std::f64::consts::PI / (2.0 * (2.0 * n + 1.0))).sin()
}

/// The per-tick gain the executor allows: half of [`stability_bound`].
pub fn allowed_gain(delay_ticks: u32) -> f64 {
    0.5 * stability_bound(delay_ticks)
}

/// Caps the diagonal of `damping` (given in the frame whose rotation in the base frame is
/// `frame`, as a command's damping is) so that no axis's per-tick gain exceeds
/// [`allowed_gain`] for `delay_ticks`; off-diagonal entries are scaled with their axes, so the
/// matrix stays symmetric. Returns whether any axis was capped. Does nothing without delay or
/// when the mass matrix cannot be inverted. Allocation-free.
pub fn cap_damping(
    damping: &mut Damping,
    frame: &Matrix3<f64>,
    model: &RobotModel,
    period_s: f64,
    delay_ticks: u32,
) -> bool {
    if delay_ticks == 0 || period_s <= 0.0 {
        return false;
    }
    let Some(m_inv) = model.mass.cholesky().map(|c| c.inverse()) else {
        return false;
    };
    // J M^-1 J^T in the base frame, then in the damping's frame.
    let a_base = model.jacobian * m_inv * model.jacobian.transpose();
    let mut big = Matrix6::zeros();
    big.fixed_view_mut::<3, 3>(0, 0).copy_from(frame);
    big.fixed_view_mut::<3, 3>(3, 3).copy_from(frame);
    let a = big.transpose() * a_base * big;
    let gain = allowed_gain(delay_ticks);
    let mut scale = Vector6::repeat(1.0);
    let mut capped = false;
    for i in 0..6 {
        let d = damping[(i, i)];
        let inv_mass = a[(i, i)];
        if d <= 0.0 || inv_mass <= 0.0 || !inv_mass.is_finite() {
            continue;
        }
        let limit = gain / (inv_mass * period_s);
        if d > limit {
            scale[i] = limit / d;
            capped = true;
        }
    }
    if capped {
        for r in 0..6 {
            for c in 0..6 {
                damping[(r, c)] *= (scale[r] * scale[c]).sqrt();
            }
        }
    }
    capped
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spatial::{Jacobian, JointMatrix, JointVector, diagonal6};

    #[test]
    fn the_bound_is_that_of_the_delayed_difference_equation() {
        assert!((stability_bound(0) - 2.0).abs() < 1e-12);
        assert!((stability_bound(1) - 1.0).abs() < 1e-12);
        assert!((stability_bound(2) - 0.618_034).abs() < 1e-6);
        // Simulate v[k+1] = v[k] - a v[k-n] just inside and just outside the bound.
        for n in 0..4usize {
            let b = stability_bound(n as u32);
            for (a, grows) in [(0.95 * b, false), (1.05 * b, true)] {
                let mut v = vec![0.0; n + 1];
                v[n] = 1.0;
                for k in n..4000 {
                    let next = v[k] - a * v[k - n];
                    v.push(next);
                }
                let tail = v[3900..].iter().fold(0.0f64, |m, x| m.max(x.abs()));
                assert_eq!(tail > 1.0, grows, "n {n}, a {a}: tail {tail}");
            }
        }
    }

    /// A model whose Jacobian is [I6 | 0] and whose mass matrix is diagonal: the effective
    /// inertia of axis i is M_ii.
    fn model(masses: [f64; 7]) -> RobotModel {
        let mut j = Jacobian::zeros();
        for i in 0..6 {
            j[(i, i)] = 1.0;
        }
        RobotModel {
            mass: JointMatrix::from_diagonal(&JointVector::from_column_slice(&masses)),
            coriolis: JointVector::zeros(),
            gravity: JointVector::zeros(),
            jacobian: j,
            body_jacobian: j,
        }
    }

    #[test]
    fn only_axes_past_the_gain_are_capped() {
        // Yaw inertia 0.06 kg m^2: 50 Nms/rad is a gain of 0.83 per tick, past the 0.5 allowed
        // with one tick of delay; the cap is 0.5 x 0.06 / 0.001 = 30 Nms/rad.
        let m = model([3.0, 3.0, 3.0, 0.1, 0.1, 0.06, 1.0]);
        let mut d = diagonal6(&[190.0, 190.0, 190.0, 50.0, 50.0, 50.0]);
        assert!(cap_damping(&mut d, &Matrix3::identity(), &m, 0.001, 1));
        assert!((d[(5, 5)] - 30.0).abs() < 1e-9, "{}", d[(5, 5)]);
        assert_eq!(d[(0, 0)], 190.0);
        assert_eq!(d[(3, 3)], 50.0);
        // Without delay nothing changes.
        let mut d0 = diagonal6(&[190.0, 190.0, 190.0, 50.0, 50.0, 50.0]);
        assert!(!cap_damping(&mut d0, &Matrix3::identity(), &m, 0.001, 0));
        assert_eq!(d0[(5, 5)], 50.0);
    }

    #[test]
    fn the_axes_are_those_of_the_damping_frame() {
        // The damping's frame turned 90 degrees about x: its y axis is the base's z (0.06 kg m^2
        // about it), its z the base's -y (0.1).
        let m = model([3.0, 3.0, 3.0, 0.1, 0.1, 0.06, 1.0]);
        let frame =
            nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
        let mut d = diagonal6(&[0.0, 0.0, 0.0, 80.0, 80.0, 80.0]);
        assert!(cap_damping(&mut d, frame.matrix(), &m, 0.001, 1));
        assert!((d[(4, 4)] - 30.0).abs() < 1e-9, "{}", d[(4, 4)]);
        assert!((d[(5, 5)] - 50.0).abs() < 1e-9, "{}", d[(5, 5)]);
        assert!((d[(3, 3)] - 50.0).abs() < 1e-9, "{}", d[(3, 3)]);
    }
}
