//! What the safety monitor observed when it stopped a trial: a limit or reflex that tripped, or a
//! fault (a watchdog, or a world that stopped being physical). Named from what the executor saw,
//! never from what a plugin says about itself.

use serde::Serialize;
use std::fmt;

/// Names of the six Cartesian axes, TCP frame.
pub const AXES: [&str; 6] = ["fx", "fy", "fz", "tx", "ty", "tz"];

/// Which limit tripped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Limit {
    /// |F_ff| on an axis.
    FeedForward,
    /// |F_cmd| (the whole commanded Cartesian wrench) on an axis.
    Wrench,
    /// A stiffness entry out of range.
    Stiffness,
    /// A damping entry out of range.
    Damping,
    /// Measured TCP linear speed.
    TcpSpeed,
    /// Measured TCP angular speed.
    TcpAngularSpeed,
    /// The TCP left the workspace box around the hole.
    Workspace,
    /// Measured external force above the reflex threshold.
    ContactForce,
    /// Measured external torque above the reflex threshold.
    ContactTorque,
    /// A value in the command was NaN or infinite.
    NonFinite,
}

/// Who produced the value that tripped a command limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// The active primitive (or script) wrote it into the command.
    Primitive,
    /// The policy's raw output F_df.
    Policy,
    /// The filter's output F_ff.
    Filter,
    /// The robot's measured state.
    Measured,
    /// The control law's result (the commanded wrench or the joint torques).
    ControlLaw,
}

/// A limit that tripped, with the value seen and the bound it broke.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Violation {
    /// Which limit.
    pub limit: Limit,
    /// Where the value came from.
    pub source: Source,
    /// Axis index (0..6: fx fy fz tx ty tz), when the limit is per axis.
    pub axis: Option<u8>,
    /// The value seen (NaN for a non-finite value; serialised as null).
    pub value: f64,
    /// The bound it broke.
    pub bound: f64,
    /// Trial time when it tripped [s].
    pub time_s: f64,
}

/// A fault: the trial could not go on safely, though no limit was broken.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "fault")]
pub enum Fault {
    /// A policy call did not return within the inference deadline (virtual time).
    PolicyStalled {
        /// How long the executor waited [s].
        waited_s: f64,
    },
    /// The policy stalled in an earlier trial and is still blocked; this trial could not use it.
    PolicyLost,
    /// Real time: the latest policy action was older than the action-age limit.
    ActionStale {
        /// Its age [s].
        age_s: f64,
    },
    /// Real time: ticks in a row whose computation overran the 1 ms period.
    Overruns {
        /// How many in a row.
        in_a_row: u32,
    },
    /// The simulated (or measured) world left physical bounds.
    Unphysical {
        /// What (`tcp speed`, `contact force`, `state`).
        quantity: &'static str,
        /// The value seen.
        value: f64,
        /// The physical bound.
        bound: f64,
    },
    /// The task's success condition failed to evaluate.
    Condition {
        /// The script error.
        message: String,
    },
    /// The robot ended the motion itself (a reflex, its own limits, a lost link, a stop), with
    /// the robot's reason. Nothing more can be commanded through it in this trial.
    Robot {
        /// The robot's reason, as its client library reports it.
        reason: String,
    },
    /// A stop was asked for from outside the loop (Ctrl-C in `tacdiff run`, another thread's
    /// [`crate::stop::StopRequest`]); the executor held the pose and ramped the feed-forward out.
    StopRequested,
}

fn unit(limit: Limit, axis: Option<u8>) -> &'static str {
    match limit {
        Limit::FeedForward | Limit::Wrench => match axis {
            Some(a) if a >= 3 => "Nm",
            _ => "N",
        },
        Limit::Stiffness => match axis {
            Some(a) if a >= 3 => "Nm/rad",
            _ => "N/m",
        },
        Limit::Damping => match axis {
            Some(a) if a >= 3 => "Nms/rad",
            _ => "Ns/m",
        },
        Limit::TcpSpeed => "m/s",
        Limit::TcpAngularSpeed => "rad/s",
        Limit::Workspace => "m",
        Limit::ContactForce => "N",
        Limit::ContactTorque => "Nm",
        Limit::NonFinite => "",
    }
}

impl fmt::Display for Limit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Limit::FeedForward => "feed-forward limit",
            Limit::Wrench => "commanded wrench limit",
            Limit::Stiffness => "stiffness range",
            Limit::Damping => "damping range",
            Limit::TcpSpeed => "TCP speed limit",
            Limit::TcpAngularSpeed => "TCP angular speed limit",
            Limit::Workspace => "workspace box",
            Limit::ContactForce => "contact force reflex",
            Limit::ContactTorque => "contact torque reflex",
            Limit::NonFinite => "non-finite value",
        })
    }
}

impl fmt::Display for Source {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Source::Primitive => "the primitive's command",
            Source::Policy => "the policy's output",
            Source::Filter => "the filter's output",
            Source::Measured => "the measured state",
            Source::ControlLaw => "the control law",
        })
    }
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let axis = self.axis.and_then(|a| AXES.get(a as usize)).map_or(String::new(), |a| format!(" {a}"));
        if self.limit == Limit::NonFinite {
            return write!(f, "non-finite value{axis} in {} at {:.3} s", self.source, self.time_s);
        }
        let u = unit(self.limit, self.axis);
        let value = if self.value.abs() >= 1e6 {
            format!("{:.3e}", self.value)
        } else {
            format!("{:.4}", self.value)
        };
        write!(
            f,
            "{}{axis}: {value} {u} beyond {:.4} {u} ({}, at {:.3} s)",
            self.limit, self.bound, self.source, self.time_s
        )
    }
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Fault::PolicyStalled { waited_s } => {
                write!(f, "policy stalled: no action within the {waited_s:.1} s inference deadline")
            }
            Fault::PolicyLost => f.write_str("policy unavailable: it stalled in an earlier trial"),
            Fault::ActionStale { age_s } => write!(f, "policy action stale: {:.1} ms old", age_s * 1e3),
            Fault::Overruns { in_a_row } => write!(f, "{in_a_row} control-tick overruns of 1 ms in a row"),
            Fault::Unphysical { quantity, value, .. } if !value.is_finite() => {
                write!(f, "non-finite {quantity}")
            }
            Fault::Unphysical { quantity, value, bound } => {
                write!(f, "unphysical {quantity}: {value:.4} beyond the physical bound {bound}")
            }
            Fault::Condition { message } => write!(f, "success condition failed to evaluate: {message}"),
            Fault::Robot { reason } => write!(f, "robot stopped the motion: {reason}"),
            Fault::StopRequested => f.write_str("stopped on request (Ctrl-C or a stop from another thread)"),
        }
    }
}
