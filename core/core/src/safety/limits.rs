//! The task's Cartesian limits, reflexes and watchdog settings (the `safety:` section of a task).
//!
//! Defaults come from the largest values the shipped tasks need, measured over seeds 0-99 on
//! every shipped expert task, with margin (see doc/safety.md for the measurement). A task may
//! tighten or widen them within hard ceilings: a task file cannot switch a limit off.

use crate::command::HOLD_STIFFNESS;
use serde::{Deserialize, Serialize};

/// Limits in force on every tick, whatever produced the command (primitive, script, policy,
/// filter).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SafetyLimits {
    /// |F_ff| per axis, TCP frame [N x3, Nm x3]: the feed-forward wrench after the filter.
    pub feed_forward: [f64; 6],
    /// |F_cmd| per axis, TCP frame [N x3, Nm x3]: the whole commanded Cartesian wrench
    /// (feed-forward + K e + D e_dot + Lambda x_ddot_d).
    pub wrench: [f64; 6],
    /// Largest stiffness a command may ask for [N/m x3, Nm/rad x3]; negative is refused too.
    pub stiffness: [f64; 6],
    /// Largest damping a command may ask for [Ns/m x3, Nms/rad x3]; negative is refused too.
    pub damping: [f64; 6],
    /// Measured TCP linear speed limit [m/s].
    pub tcp_speed_m_s: f64,
    /// Measured TCP angular speed limit [rad/s].
    pub tcp_angular_speed_rad_s: f64,
    /// Half-size of the box, aligned with the base frame and centred on the nominal hole, that
    /// the TCP must stay in [m].
    pub workspace_m: f64,
    /// Contact reflex: measured external force magnitude that stops the task [N].
    pub contact_force_n: f64,
    /// Contact reflex: measured external torque magnitude that stops the task [Nm].
    pub contact_torque_nm: f64,
    /// The reflex acts on force and torque sustained this long [s]: the smallest magnitude over
    /// the window must pass the threshold. A one-step impact impulse in simulation (350-625 N
    /// for one 1 ms step when the peg lands, measured) is not a force the arm exerts, and a
    /// joint-torque estimate such as the Franka's never shows it; a sustained overload trips
    /// within this time.
    pub contact_reflex_s: f64,
    /// How long a stop ramps the feed-forward to zero while holding the pose [s].
    pub stop_ramp_s: f64,
    /// Stiffness of the hold during a stop [N/m x3, Nm/rad x3] (damping ratio 1).
    pub hold_stiffness: [f64; 6],
    /// Wall-clock deadline of one policy call in virtual time [s]: a call that takes longer
    /// ends the trial as a fault instead of hanging the run.
    pub inference_deadline_s: f64,
    /// Real time: the policy's latest action may be at most this old [s].
    pub action_age_s: f64,
    /// Real time: this many 1 ms overruns in a row stop the task.
    pub overruns_in_a_row: u32,
}

impl Default for SafetyLimits {
    fn default() -> Self {
        Self {
            feed_forward: DEFAULT_FEED_FORWARD,
            wrench: DEFAULT_WRENCH,
            stiffness: [5000.0, 5000.0, 5000.0, 1000.0, 1000.0, 1000.0],
            damping: [1000.0, 1000.0, 1000.0, 100.0, 100.0, 100.0],
            tcp_speed_m_s: 0.5,
            tcp_angular_speed_rad_s: 2.0,
            workspace_m: 0.3,
            contact_force_n: DEFAULT_CONTACT_FORCE_N,
            contact_torque_nm: DEFAULT_CONTACT_TORQUE_NM,
            contact_reflex_s: 0.005,
            stop_ramp_s: 0.05,
            hold_stiffness: HOLD_STIFFNESS,
            inference_deadline_s: 10.0,
            action_age_s: 0.2,
            overruns_in_a_row: 10,
        }
    }
}

/// Default feed-forward limit [N x3, Nm x3].
pub const DEFAULT_FEED_FORWARD: [f64; 6] = [60.0, 60.0, 60.0, 15.0, 15.0, 15.0];
/// Default commanded-wrench limit [N x3, Nm x3].
pub const DEFAULT_WRENCH: [f64; 6] = [60.0, 60.0, 60.0, 45.0, 45.0, 45.0];
/// Default contact-force reflex [N].
pub const DEFAULT_CONTACT_FORCE_N: f64 = 150.0;
/// Default contact-torque reflex [Nm].
pub const DEFAULT_CONTACT_TORQUE_NM: f64 = 20.0;

/// Ceilings no task may exceed: a task can widen a limit for a stronger skill, never switch it
/// off. Force-limit and stiffness ceilings follow the Panda's published Cartesian capabilities
/// (doc/safety.md).
const CEILING_FORCE_N: f64 = 500.0;
const CEILING_TORQUE_NM: f64 = 100.0;
const CEILING_STIFFNESS: [f64; 6] = [10000.0, 10000.0, 10000.0, 2000.0, 2000.0, 2000.0];
const CEILING_DAMPING: [f64; 6] = [2000.0, 2000.0, 2000.0, 400.0, 400.0, 400.0];

/// Longest reflex window [s] (the monitor keeps this many 1 ms samples).
pub const MAX_REFLEX_WINDOW_S: f64 = 0.05;

/// One problem with a task's limits: the field and what is wrong.
#[derive(Clone, Debug, PartialEq)]
pub struct LimitError {
    /// Dotted key below `safety` (`wrench`, `tcp_speed_m_s`).
    pub field: &'static str,
    /// What is wrong, with the allowed range and unit.
    pub message: String,
}

fn in_range(x: f64, lo: f64, hi: f64) -> bool {
    x.is_finite() && x > lo && x <= hi
}

fn check6(
    out: &mut Vec<LimitError>,
    field: &'static str,
    v: &[f64; 6],
    ceiling: [f64; 6],
    units: (&str, &str),
) {
    if v.iter().zip(ceiling.iter()).any(|(x, c)| !in_range(*x, 0.0, *c)) {
        out.push(LimitError {
            field,
            message: format!(
                "safety.{field} must be six positive values [{a} x3, {b} x3] no larger than {ceiling:?}, got {v:?}",
                a = units.0,
                b = units.1
            ),
        });
    }
}

fn check1(out: &mut Vec<LimitError>, field: &'static str, x: f64, hi: f64, unit: &str) {
    if !in_range(x, 0.0, hi) {
        out.push(LimitError {
            field,
            message: format!("safety.{field} must be in (0, {hi}] {unit}, got {x}"),
        });
    }
}

impl SafetyLimits {
    /// Every problem with these limits (empty when they can be used).
    pub fn problems(&self) -> Vec<LimitError> {
        let mut out = Vec::new();
        let wrench_ceiling = [
            CEILING_FORCE_N,
            CEILING_FORCE_N,
            CEILING_FORCE_N,
            CEILING_TORQUE_NM,
            CEILING_TORQUE_NM,
            CEILING_TORQUE_NM,
        ];
        check6(&mut out, "feed_forward", &self.feed_forward, wrench_ceiling, ("N", "Nm"));
        check6(&mut out, "wrench", &self.wrench, wrench_ceiling, ("N", "Nm"));
        check6(&mut out, "stiffness", &self.stiffness, CEILING_STIFFNESS, ("N/m", "Nm/rad"));
        check6(&mut out, "damping", &self.damping, CEILING_DAMPING, ("Ns/m", "Nms/rad"));
        check6(&mut out, "hold_stiffness", &self.hold_stiffness, self.stiffness, ("N/m", "Nm/rad"));
        check1(&mut out, "tcp_speed_m_s", self.tcp_speed_m_s, 1.7, "m/s (the Panda's Cartesian limit)");
        check1(&mut out, "tcp_angular_speed_rad_s", self.tcp_angular_speed_rad_s, 2.5, "rad/s");
        check1(&mut out, "workspace_m", self.workspace_m, 1.0, "m");
        check1(&mut out, "contact_force_n", self.contact_force_n, CEILING_FORCE_N, "N");
        check1(&mut out, "contact_torque_nm", self.contact_torque_nm, CEILING_TORQUE_NM, "Nm");
        check1(&mut out, "contact_reflex_s", self.contact_reflex_s, MAX_REFLEX_WINDOW_S, "s");
        check1(&mut out, "stop_ramp_s", self.stop_ramp_s, 1.0, "s");
        check1(&mut out, "inference_deadline_s", self.inference_deadline_s, 600.0, "s");
        check1(&mut out, "action_age_s", self.action_age_s, 10.0, "s");
        if !(1..=1000).contains(&self.overruns_in_a_row) {
            out.push(LimitError {
                field: "overruns_in_a_row",
                message: format!(
                    "safety.overruns_in_a_row must be in 1..=1000, got {}",
                    self.overruns_in_a_row
                ),
            });
        }
        out
    }
}
