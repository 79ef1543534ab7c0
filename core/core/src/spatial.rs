//! Spatial quantities on nalgebra, in SI units.
//!
//! Six-vectors are stacked linear part first: a [`Wrench`] is (f_x, f_y, f_z [N], tau_x, tau_y,
//! tau_z [Nm]); a [`Twist`] is (v_x, v_y, v_z [m/s], omega_x, omega_y, omega_z [rad/s]).

use nalgebra::{Isometry3, Matrix3, Matrix6, SMatrix, SVector, UnitQuaternion, Vector3, Vector6};

/// Number of joints of the arms tacdiff drives (the Franka Panda / FR3). Fixed at compile time so
/// that the 1 kHz path works on stack-allocated matrices only.
pub const JOINTS: usize = 7;

/// A pose: the tool centre point (TCP) in the robot base frame.
pub type Pose = Isometry3<f64>;
/// Force and torque, stacked (f, tau) [N, Nm].
pub type Wrench = Vector6<f64>;
/// Linear and angular velocity, stacked (v, omega) [m/s, rad/s].
pub type Twist = Vector6<f64>;
/// A 6x6 Cartesian stiffness K [N/m on the diagonal's first three, Nm/rad on the last three].
pub type Stiffness = Matrix6<f64>;
/// A 6x6 Cartesian damping D [N s/m, Nm s/rad].
pub type Damping = Matrix6<f64>;
/// One value per joint.
pub type JointVector = SVector<f64, JOINTS>;
/// Joint-space matrix (mass matrix M(q)) [kg m^2].
pub type JointMatrix = SMatrix<f64, JOINTS, JOINTS>;
/// A 6 x 7 Jacobian mapping joint velocities to a twist.
pub type Jacobian = SMatrix<f64, 6, JOINTS>;

/// Diagonal stiffness from six values (three translational [N/m], three rotational [Nm/rad]).
pub fn diagonal6(values: &[f64; 6]) -> Matrix6<f64> {
    Matrix6::from_diagonal(&Vector6::from_column_slice(values))
}

/// Damping for a diagonal stiffness: D_ii = 2 zeta sqrt(K_ii), the unit-inertia convention of
/// libfranka's Cartesian impedance example. A zero stiffness gets zero damping.
pub fn damping_for(stiffness: &Stiffness, damping_ratio: f64) -> Damping {
    let mut d = Matrix6::zeros();
    for i in 0..6 {
        d[(i, i)] = 2.0 * damping_ratio * stiffness[(i, i)].max(0.0).sqrt();
    }
    d
}

/// Pose error e = x_d - x as a 6-vector in the base frame: position difference [m] and the
/// rotation vector of R_d R^T [rad].
pub fn pose_error(desired: &Pose, actual: &Pose) -> Vector6<f64> {
    let dp = desired.translation.vector - actual.translation.vector;
    let dr: UnitQuaternion<f64> = desired.rotation * actual.rotation.inverse();
    let rv = dr.scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, rv.x, rv.y, rv.z)
}

/// Rotates both halves of a six-vector by `r` (frame change without translation).
pub fn rotate6(r: &Matrix3<f64>, v: &Vector6<f64>) -> Vector6<f64> {
    let a = r * Vector3::new(v[0], v[1], v[2]);
    let b = r * Vector3::new(v[3], v[4], v[5]);
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

/// Expresses a 6x6 matrix given in a frame with rotation `r` (relative to the base) in the base
/// frame: blockdiag(R, R) A blockdiag(R, R)^T.
pub fn rotate6x6(r: &Matrix3<f64>, a: &Matrix6<f64>) -> Matrix6<f64> {
    let mut big = Matrix6::zeros();
    big.fixed_view_mut::<3, 3>(0, 0).copy_from(r);
    big.fixed_view_mut::<3, 3>(3, 3).copy_from(r);
    big * a * big.transpose()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Translation3;

    #[test]
    fn pose_error_is_position_and_rotation_vector() {
        let actual = Pose::identity();
        let desired = Isometry3::from_parts(
            Translation3::new(0.1, -0.2, 0.3),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.25),
        );
        let e = pose_error(&desired, &actual);
        assert!((e - Vector6::new(0.1, -0.2, 0.3, 0.0, 0.0, 0.25)).norm() < 1e-12);
    }

    #[test]
    fn damping_follows_stiffness() {
        let k = diagonal6(&[400.0, 100.0, 0.0, 25.0, 25.0, 25.0]);
        let d = damping_for(&k, 1.0);
        assert!((d[(0, 0)] - 40.0).abs() < 1e-12);
        assert!((d[(1, 1)] - 20.0).abs() < 1e-12);
        assert_eq!(d[(2, 2)], 0.0);
    }
}
