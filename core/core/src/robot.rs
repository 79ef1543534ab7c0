//! What a driver reports each tick: the robot's state and its dynamic model.

use crate::spatial::{Jacobian, JointMatrix, JointVector, Pose, Twist, Wrench};

/// Measured state of the arm at one control tick.
#[derive(Clone, Debug)]
pub struct RobotState {
    /// Time since the start of the trial [s].
    pub time_s: f64,
    /// Joint positions q [rad].
    pub q: JointVector,
    /// Joint velocities q_dot [rad/s].
    pub dq: JointVector,
    /// Measured joint torques tau_m [Nm], including gravity compensation when the robot adds it.
    pub tau_measured: JointVector,
    /// TCP pose in the base frame.
    pub pose: Pose,
    /// TCP twist in the base frame [m/s, rad/s].
    pub twist: Twist,
    /// External wrench acting on the TCP, expressed in the TCP frame [N, Nm] (what a wrist
    /// force/torque sensor reads; Franka's K_F_ext_hat_K).
    pub external_wrench: Wrench,
}

impl Default for RobotState {
    fn default() -> Self {
        Self {
            time_s: 0.0,
            q: JointVector::zeros(),
            dq: JointVector::zeros(),
            tau_measured: JointVector::zeros(),
            pose: Pose::identity(),
            twist: Twist::zeros(),
            external_wrench: Wrench::zeros(),
        }
    }
}

/// The arm's dynamic model at the current state.
#[derive(Clone, Debug)]
pub struct RobotModel {
    /// Joint-space mass matrix M(q) [kg m^2].
    pub mass: JointMatrix,
    /// Coriolis and centrifugal torques C(q, q_dot) q_dot [Nm].
    pub coriolis: JointVector,
    /// Gravity torques g(q) [Nm].
    pub gravity: JointVector,
    /// Zero (base-frame) Jacobian J of the TCP: q_dot -> TCP twist in the base frame.
    pub jacobian: Jacobian,
    /// Body Jacobian J_body: q_dot -> TCP twist expressed in the TCP frame.
    pub body_jacobian: Jacobian,
}

impl Default for RobotModel {
    fn default() -> Self {
        Self {
            mass: JointMatrix::identity(),
            coriolis: JointVector::zeros(),
            gravity: JointVector::zeros(),
            jacobian: Jacobian::zeros(),
            body_jacobian: Jacobian::zeros(),
        }
    }
}
