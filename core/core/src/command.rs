//! The command the active primitive writes each tick: the impedance set-point and the source of
//! the feed-forward wrench.

use crate::spatial::{Damping, Pose, Stiffness, Twist, Wrench, damping_for, diagonal6};
use nalgebra::Vector6;

/// Where the feed-forward wrench F_ff comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FeedForward {
    /// A wrench in the TCP frame [N, Nm], applied as is (the expert's wiggle and push).
    Wrench(Wrench),
    /// The task's policy, through the task's filter (F_df -> F_ff).
    Policy,
}

/// The impedance controller's inputs for one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// Desired TCP pose x_d in the base frame.
    pub pose: Pose,
    /// Desired TCP twist x_dot_d in the base frame [m/s, rad/s].
    pub twist: Twist,
    /// Desired TCP acceleration x_ddot_d in the base frame [m/s^2, rad/s^2].
    pub acceleration: Vector6<f64>,
    /// Stiffness K, expressed in the frame of x_d.
    pub stiffness: Stiffness,
    /// Damping D, expressed in the frame of x_d.
    pub damping: Damping,
    /// Feed-forward source.
    pub feed_forward: FeedForward,
}

impl Command {
    /// Holds `pose` with a moderate stiffness and no feed-forward: what the executor commands when
    /// no primitive is active (before the tree starts, after a halt, after the tree ends).
    pub fn hold(pose: Pose) -> Self {
        let stiffness = diagonal6(&HOLD_STIFFNESS);
        Self {
            pose,
            twist: Twist::zeros(),
            acceleration: Vector6::zeros(),
            damping: damping_for(&stiffness, 1.0),
            stiffness,
            feed_forward: FeedForward::Wrench(Wrench::zeros()),
        }
    }
}

/// Stiffness of the safe hold [N/m x3, Nm/rad x3].
pub const HOLD_STIFFNESS: [f64; 6] = [1000.0, 1000.0, 1000.0, 60.0, 60.0, 60.0];
