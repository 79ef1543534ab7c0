//! The paper's impedance law with feed-forward wrench (its Eq. 5), the internal wrench (Eq. 6)
//! and the driver's torque limits.
//!
//! tau = J^T (F_ff + K e + D e_dot + Lambda x_ddot_d) + C q_dot + g
//!
//! The paper writes M(q) x_ddot_d inside the bracket; M(q) is the joint-space mass matrix and
//! cannot multiply a Cartesian acceleration, so the Cartesian inertia
//! Lambda = (J M^-1 J^T)^-1 stands in its place, which is what the product means dimensionally.

use crate::command::{Command, FeedForward};
use crate::robot::{RobotModel, RobotState};
use crate::spatial::{JointVector, Wrench, pose_error, rotate6, rotate6x6};
use nalgebra::{Matrix6, Vector6};

/// Inputs of the law besides the command: the resolved feed-forward wrench in the TCP frame.
#[derive(Clone, Copy, Debug)]
pub struct LawInputs<'a> {
    /// Measured state.
    pub state: &'a RobotState,
    /// Model at that state.
    pub model: &'a RobotModel,
    /// The command.
    pub command: &'a Command,
    /// F_ff in the TCP frame [N, Nm] (the filter's output, or the command's own wrench).
    pub feed_forward: &'a Wrench,
    /// Whether to add g(q) (false when the robot compensates gravity itself).
    pub add_gravity: bool,
}

/// The Cartesian wrench in the base frame the law asks for, before mapping through J^T.
pub fn cartesian_wrench(inp: &LawInputs<'_>) -> Vector6<f64> {
    let cmd = inp.command;
    let r_d = cmd.pose.rotation.to_rotation_matrix();
    let r_d = r_d.matrix();
    let r_tcp = inp.state.pose.rotation.to_rotation_matrix();
    let e = pose_error(&cmd.pose, &inp.state.pose);
    let e_dot = cmd.twist - inp.state.twist;
    // K and D are given in the desired frame: rotate the errors in, the wrench back out.
    let k_base = rotate6x6(r_d, &cmd.stiffness);
    let d_base = rotate6x6(r_d, &cmd.damping);
    let ff_base = rotate6(r_tcp.matrix(), inp.feed_forward);
    let mut f = ff_base + k_base * e + d_base * e_dot;
    if cmd.acceleration.iter().any(|a| *a != 0.0) {
        f += cartesian_inertia(inp.model) * cmd.acceleration;
    }
    f
}

/// Lambda = (J M^-1 J^T)^-1, with a small damping on the inversion so a singular pose degrades
/// smoothly instead of exploding.
pub fn cartesian_inertia(model: &RobotModel) -> Matrix6<f64> {
    let Some(m_inv) = model.mass.try_inverse() else {
        return Matrix6::zeros();
    };
    let a = model.jacobian * m_inv * model.jacobian.transpose() + Matrix6::identity() * 1e-6;
    a.try_inverse().unwrap_or_else(Matrix6::zeros)
}

/// The joint torques of the law, before limits.
pub fn joint_torques(inp: &LawInputs<'_>) -> JointVector {
    torques_from_wrench(inp.model, &cartesian_wrench(inp), inp.add_gravity)
}

/// tau = J^T F + C q_dot (+ g) for a Cartesian wrench F in the base frame.
pub fn torques_from_wrench(model: &RobotModel, wrench_base: &Vector6<f64>, add_gravity: bool) -> JointVector {
    let mut tau = model.jacobian.transpose() * wrench_base + model.coriolis;
    if add_gravity {
        tau += model.gravity;
    }
    tau
}

/// The paper's internal wrench F_in = J_body^+T (tau_m - C q_dot - g), in the TCP frame.
///
/// With J_body^+ = J^T (J J^T)^-1, its transpose is (J J^T)^-1 J: one 6x6 solve, no SVD.
pub fn internal_wrench(model: &RobotModel, tau_measured: &JointVector) -> Wrench {
    let j = &model.body_jacobian;
    let rhs = j * (tau_measured - model.coriolis - model.gravity);
    let jjt = j * j.transpose();
    match jjt.cholesky() {
        Some(c) => c.solve(&rhs),
        None => Wrench::zeros(),
    }
}

/// Torque and torque-rate limits of a driver.
#[derive(Clone, Copy, Debug)]
pub struct TorqueLimits {
    /// |tau_i| <= this [Nm].
    pub torque: JointVector,
    /// |tau_i - tau_i,prev| <= this per tick [Nm] (rate [Nm/s] x period [s]).
    pub step: f64,
}

impl TorqueLimits {
    /// Clamps `tau` to the torque limit and to within `step` of `previous`. Non-finite values
    /// become the previous command, so a NaN never reaches the robot.
    pub fn apply(&self, tau: &mut JointVector, previous: &JointVector) {
        for i in 0..tau.len() {
            let t = if tau[i].is_finite() { tau[i] } else { previous[i] };
            let t = t.clamp(previous[i] - self.step, previous[i] + self.step);
            tau[i] = t.clamp(-self.torque[i], self.torque[i]);
        }
    }
}

/// Resolves the feed-forward wrench of a command when it is a direct wrench.
pub fn direct_feed_forward(cmd: &Command) -> Option<Wrench> {
    match cmd.feed_forward {
        FeedForward::Wrench(w) => Some(w),
        FeedForward::Policy => None,
    }
}

#[cfg(test)]
#[allow(clippy::field_reassign_with_default)]
mod tests {
    use super::*;
    use crate::spatial::{Jacobian, JointMatrix, Pose, diagonal6};
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    /// A model whose Jacobian is [I6 | 0] and mass matrix diag(1..7): every term can be done by
    /// hand.
    fn simple_model() -> RobotModel {
        let mut j = Jacobian::zeros();
        for i in 0..6 {
            j[(i, i)] = 1.0;
        }
        RobotModel {
            mass: JointMatrix::from_diagonal(&JointVector::from_fn(|i, _| (i + 1) as f64)),
            coriolis: JointVector::from_fn(|i, _| 0.1 * i as f64),
            gravity: JointVector::from_fn(|i, _| if i == 2 { 9.81 } else { 0.0 }),
            jacobian: j,
            body_jacobian: j,
        }
    }

    #[test]
    fn control_law_matches_a_hand_computed_case() {
        let model = simple_model();
        let mut state = RobotState::default();
        state.pose = Pose::from_parts(Translation3::new(0.5, 0.0, 0.3), UnitQuaternion::identity());
        state.twist = Vector6::new(0.1, 0.0, 0.0, 0.0, 0.0, 0.2);
        let mut cmd = Command::hold(Pose::from_parts(
            Translation3::new(0.51, 0.0, 0.28),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.01),
        ));
        cmd.stiffness = diagonal6(&[1000.0, 1000.0, 500.0, 50.0, 50.0, 50.0]);
        cmd.damping = diagonal6(&[60.0, 60.0, 40.0, 5.0, 5.0, 5.0]);
        cmd.acceleration = Vector6::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0);
        let ff = Wrench::new(0.0, 0.0, 5.0, 0.0, 0.0, 0.0);
        let tau = joint_torques(&LawInputs {
            state: &state,
            model: &model,
            command: &cmd,
            feed_forward: &ff,
            add_gravity: true,
        });
        // x: K e = 1000 * 0.01 = 10, D e_dot = 60 * -0.1 = -6, coriolis 0 -> 4.
        // z: ff 5 + 500 * -0.02 = -10 + Lambda_zz * 1 (= M_33 = 3, plus the 1e-6 regulariser) +
        //    coriolis 0.2 + g 9.81.
        // yaw: 50 * 0.01 + 5 * -0.2 + coriolis 0.5.
        let lambda_zz = 1.0 / (1.0 / 3.0 + 1e-6);
        let expected = [4.0, 0.1, 5.0 - 10.0 + lambda_zz + 0.2 + 9.81, 0.3, 0.4, 0.5 - 1.0 + 0.5, 0.6];
        for i in 0..7 {
            assert!((tau[i] - expected[i]).abs() < 1e-9, "joint {i}: {} vs {}", tau[i], expected[i]);
        }
    }

    #[test]
    fn feed_forward_is_rotated_from_the_tcp_frame() {
        let model = simple_model();
        let mut state = RobotState::default();
        // TCP pointing down: its z is the base's -z.
        let down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        state.pose = Pose::from_parts(Translation3::new(0.0, 0.0, 0.0), down);
        let mut cmd = Command::hold(state.pose);
        cmd.stiffness = Matrix6::zeros();
        cmd.damping = Matrix6::zeros();
        let ff = Wrench::new(0.0, 0.0, 7.0, 0.0, 0.0, 0.0);
        let f = cartesian_wrench(&LawInputs {
            state: &state,
            model: &model,
            command: &cmd,
            feed_forward: &ff,
            add_gravity: false,
        });
        assert!((f[2] + 7.0).abs() < 1e-12);
    }

    #[test]
    fn internal_wrench_inverts_the_jacobian_transpose() {
        // A full-rank, non-trivial body Jacobian: F_in must recover F from tau = J^T F + C + g.
        let mut model = simple_model();
        model.body_jacobian =
            Jacobian::from_fn(|r, c| ((r * 7 + c) as f64 * 0.37).sin() + if r == c { 2.0 } else { 0.0 });
        let f = Wrench::new(1.0, -2.0, 3.0, 0.1, -0.2, 0.3);
        let tau_m = model.body_jacobian.transpose() * f + model.coriolis + model.gravity;
        let f_in = internal_wrench(&model, &tau_m);
        assert!((f_in - f).norm() < 1e-9, "{f_in:?}");
    }

    #[test]
    fn limits_clamp_torque_and_rate_and_drop_nan() {
        let limits = TorqueLimits { torque: JointVector::repeat(10.0), step: 1.0 };
        let prev = JointVector::from_column_slice(&[0.0, 9.5, 0.0, 0.0, 0.0, 0.0, 3.0]);
        let mut tau = JointVector::from_column_slice(&[5.0, 20.0, -0.5, f64::NAN, 0.0, 0.0, 2.5]);
        limits.apply(&mut tau, &prev);
        assert_eq!(tau.as_slice(), &[1.0, 10.0, -0.5, 0.0, 0.0, 0.0, 2.5]);
    }
}
