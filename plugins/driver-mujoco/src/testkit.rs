//! A minimal Cartesian impedance loop for this crate's tests, benchmark and tools (the real
//! control law lives in the core's executor).

use nalgebra::Matrix6;
use tacdiff_core::robot::{RobotModel, RobotState};
use tacdiff_core::spatial::{JointMatrix, JointVector, Pose, Wrench, pose_error};

/// Gains and targets of [`impedance_torque`].
#[derive(Clone, Debug)]
pub struct Impedance {
    /// Desired TCP pose (base frame).
    pub target: Pose,
    /// Stiffness (x, y, z [N/m], rx, ry, rz [Nm/rad]) along the base axes.
    pub stiffness: [f64; 6],
    /// Damping (base axes) [N s/m, Nm s/rad].
    pub damping: [f64; 6],
    /// Feed-forward wrench in the TCP frame (force the arm applies) [N, Nm].
    pub feed_forward_tcp: Wrench,
    /// Null-space joint stiffness towards `q_rest` [Nm/rad] and damping [Nm s/rad].
    pub null_stiffness: f64,
    /// Null-space joint damping [Nm s/rad].
    pub null_damping: f64,
    /// Rest configuration for the null space.
    pub q_rest: JointVector,
}

impl Impedance {
    /// The usual gains: 2000 N/m, 100 Nm/rad, damping 2 sqrt(K) (unit-inertia convention).
    pub fn new(target: Pose, q_rest: JointVector) -> Self {
        let k: [f64; 6] = [2000.0, 2000.0, 2000.0, 100.0, 100.0, 100.0];
        let mut d = [0.0; 6];
        for i in 0..6 {
            d[i] = 2.0 * k[i].sqrt();
        }
        Self {
            target,
            stiffness: k,
            damping: d,
            feed_forward_tcp: Wrench::zeros(),
            null_stiffness: 5.0,
            null_damping: 1.0,
            q_rest,
        }
    }

    /// Sets stiffness on the TCP z (the hole axis when pointing into the hole) to `kz` and keeps
    /// its damping.
    pub fn with_axis_stiffness(mut self, kz: f64) -> Self {
        self.stiffness[2] = kz;
        self
    }
}

/// The Cartesian force the impedance law commands (base frame), without the feed-forward.
pub fn spring_damper(imp: &Impedance, state: &RobotState) -> Wrench {
    let e = pose_error(&imp.target, &state.pose);
    let mut f = Wrench::zeros();
    for i in 0..6 {
        f[i] = imp.stiffness[i] * e[i] - imp.damping[i] * state.twist[i];
    }
    f
}

/// Feed-forward wrench in the base frame.
pub fn feed_forward_base(imp: &Impedance, state: &RobotState) -> Wrench {
    let r = state.pose.rotation.to_rotation_matrix().into_inner();
    tacdiff_core::spatial::rotate6(&r, &imp.feed_forward_tcp)
}

/// tau = J^T (K e - D v + F_ff) + C dq + null-space term (gravity is added by the driver).
pub fn impedance_torque(imp: &Impedance, state: &RobotState, model: &RobotModel) -> JointVector {
    let f = spring_damper(imp, state) + feed_forward_base(imp, state);
    let j = &model.jacobian;
    let mut tau = j.transpose() * f + model.coriolis;
    let jjt: Matrix6<f64> = j * j.transpose();
    if let Some(inv) = jjt.try_inverse() {
        let n = JointMatrix::identity() - j.transpose() * inv * j;
        tau += n * (imp.null_stiffness * (imp.q_rest - state.q) - imp.null_damping * state.dq);
    }
    tau
}
