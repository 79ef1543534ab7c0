//! The per-tick safety checks: on the measured state before the tree runs, on the command and the
//! feed-forward after it, and on the whole commanded wrench before it becomes joint torques.
//! Allocation-free; every check is a few comparisons.

use super::limits::SafetyLimits;
use super::violation::{Fault, Limit, Source, Violation};
use crate::command::Command;
use crate::robot::RobotState;
use crate::spatial::{Pose, Wrench};
use nalgebra::{Matrix6, Vector3};
use serde::Serialize;

/// Bounds no real arm reaches: beyond them the world (a simulator, usually) has gone unphysical
/// and the trial is a fault, not a result. The Panda's Cartesian limits are 1.7 m/s and
/// 2.5 rad/s (these bounds leave 20 % for estimation noise); its payload is 3 kg, so a sustained
/// contact force of 5 kN cannot come from the arm. Measured: the MuJoCo Cyl-S scene jumps from
/// below 0.1 m/s to 2.3-5.9 m/s within one 1 ms step in 8 of 100 trials (contact blow-ups).
const UNPHYSICAL_SPEED_M_S: f64 = 2.0;
const UNPHYSICAL_ANGULAR_SPEED_RAD_S: f64 = 3.0;
const UNPHYSICAL_FORCE_N: f64 = 5000.0;

/// Samples the reflex window can hold (50 ms at 1 kHz, [`super::limits::MAX_REFLEX_WINDOW_S`]).
const WINDOW: usize = 64;

/// The last few magnitudes of a measured signal, for "sustained" checks without allocating.
#[derive(Clone, Debug)]
struct Window {
    values: [f64; WINDOW],
    len: usize,
    next: usize,
    filled: usize,
}

impl Window {
    fn new(len: usize) -> Self {
        Self { values: [0.0; WINDOW], len: len.clamp(1, WINDOW), next: 0, filled: 0 }
    }
    fn reset(&mut self) {
        self.next = 0;
        self.filled = 0;
    }
    /// Adds a sample; the smallest of the last `len` (0 until the window is full).
    fn push(&mut self, x: f64) -> f64 {
        self.values[self.next] = x;
        self.next = (self.next + 1) % self.len;
        self.filled = (self.filled + 1).min(self.len);
        if self.filled < self.len {
            return 0.0;
        }
        self.values[..self.len].iter().fold(f64::INFINITY, |a, b| a.min(*b))
    }
}

/// What stopped a trial: a limit or a fault.
#[derive(Clone, Debug, PartialEq)]
pub enum Trip {
    /// A limit or reflex.
    Limit(Violation),
    /// A fault.
    Fault(Fault),
}

/// The largest values a trial reached, for choosing limits and for reports.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Peaks {
    /// max |F_ff| per axis [N x3, Nm x3].
    pub feed_forward: [f64; 6],
    /// max |F_cmd| per axis, TCP frame [N x3, Nm x3].
    pub wrench: [f64; 6],
    /// max stiffness diagonal per axis [N/m x3, Nm/rad x3].
    pub stiffness: [f64; 6],
    /// max damping diagonal per axis [Ns/m x3, Nms/rad x3].
    pub damping: [f64; 6],
    /// max TCP linear speed [m/s].
    pub tcp_speed_m_s: f64,
    /// max TCP angular speed [rad/s].
    pub tcp_angular_speed_rad_s: f64,
    /// max distance from the nominal hole along any base axis [m].
    pub workspace_m: f64,
    /// max measured external force magnitude, any single tick [N].
    pub contact_force_n: f64,
    /// max measured external torque magnitude, any single tick [Nm].
    pub contact_torque_nm: f64,
    /// max external force magnitude sustained over the reflex window (what the reflex sees) [N].
    pub sustained_contact_force_n: f64,
    /// max external torque magnitude sustained over the reflex window [Nm].
    pub sustained_contact_torque_nm: f64,
}

fn max6(acc: &mut [f64; 6], v: impl Fn(usize) -> f64) {
    for (i, a) in acc.iter_mut().enumerate() {
        let x = v(i).abs();
        if x > *a {
            *a = x;
        }
    }
}

impl Peaks {
    /// The element-wise maximum of two peak sets (over trials).
    pub fn merge(&mut self, o: &Peaks) {
        max6(&mut self.feed_forward, |i| o.feed_forward[i]);
        max6(&mut self.wrench, |i| o.wrench[i]);
        max6(&mut self.stiffness, |i| o.stiffness[i]);
        max6(&mut self.damping, |i| o.damping[i]);
        self.tcp_speed_m_s = self.tcp_speed_m_s.max(o.tcp_speed_m_s);
        self.tcp_angular_speed_rad_s = self.tcp_angular_speed_rad_s.max(o.tcp_angular_speed_rad_s);
        self.workspace_m = self.workspace_m.max(o.workspace_m);
        self.contact_force_n = self.contact_force_n.max(o.contact_force_n);
        self.contact_torque_nm = self.contact_torque_nm.max(o.contact_torque_nm);
        self.sustained_contact_force_n = self.sustained_contact_force_n.max(o.sustained_contact_force_n);
        self.sustained_contact_torque_nm =
            self.sustained_contact_torque_nm.max(o.sustained_contact_torque_nm);
    }
}

/// The checks of one executor, with the peaks of the running trial.
#[derive(Clone, Debug)]
pub struct Monitor {
    limits: SafetyLimits,
    centre: Vector3<f64>,
    force: Window,
    torque: Window,
    /// Peaks of the current trial.
    pub peaks: Peaks,
}

fn first_nonfinite(v: &Wrench) -> Option<u8> {
    v.iter().position(|x| !x.is_finite()).map(|i| i as u8)
}

impl Monitor {
    /// A monitor for `limits` (already validated) around the nominal `hole`, for a control
    /// period of `period_s`.
    pub fn new(limits: SafetyLimits, hole: &Pose, period_s: f64) -> Self {
        let n = (limits.contact_reflex_s / period_s).round().max(1.0) as usize;
        Self {
            limits,
            centre: hole.translation.vector,
            force: Window::new(n),
            torque: Window::new(n),
            peaks: Peaks::default(),
        }
    }

    /// The limits in force.
    pub fn limits(&self) -> &SafetyLimits {
        &self.limits
    }

    /// New trial: peaks start again.
    pub fn reset(&mut self) {
        self.peaks = Peaks::default();
        self.force.reset();
        self.torque.reset();
    }

    /// The measured state: unphysical values (a fault), then speed, workspace and contact.
    pub fn check_state(&mut self, s: &RobotState, time_s: f64) -> Result<(), Trip> {
        let v = s.twist.fixed_rows::<3>(0).norm();
        let w = s.twist.fixed_rows::<3>(3).norm();
        let f = s.external_wrench.fixed_rows::<3>(0).norm();
        let t = s.external_wrench.fixed_rows::<3>(3).norm();
        let p = s.pose.translation.vector - self.centre;
        let box_m = p.amax();
        let finite = v.is_finite()
            && w.is_finite()
            && f.is_finite()
            && t.is_finite()
            && box_m.is_finite()
            && s.q.iter().chain(s.dq.iter()).chain(s.tau_measured.iter()).all(|x| x.is_finite());
        if !finite {
            return Err(Trip::Fault(Fault::Unphysical {
                quantity: "measured state",
                value: f64::NAN,
                bound: 0.0,
            }));
        }
        let f_sustained = self.force.push(f);
        let t_sustained = self.torque.push(t);
        let pk = &mut self.peaks;
        pk.sustained_contact_force_n = pk.sustained_contact_force_n.max(f_sustained);
        pk.sustained_contact_torque_nm = pk.sustained_contact_torque_nm.max(t_sustained);
        pk.tcp_speed_m_s = pk.tcp_speed_m_s.max(v);
        pk.tcp_angular_speed_rad_s = pk.tcp_angular_speed_rad_s.max(w);
        pk.workspace_m = pk.workspace_m.max(box_m);
        pk.contact_force_n = pk.contact_force_n.max(f);
        pk.contact_torque_nm = pk.contact_torque_nm.max(t);
        for (quantity, value, bound) in [
            ("TCP speed [m/s]", v, UNPHYSICAL_SPEED_M_S),
            ("TCP angular speed [rad/s]", w, UNPHYSICAL_ANGULAR_SPEED_RAD_S),
            ("sustained contact force [N]", f_sustained, UNPHYSICAL_FORCE_N),
        ] {
            if value > bound {
                return Err(Trip::Fault(Fault::Unphysical { quantity, value, bound }));
            }
        }
        let l = &self.limits;
        let trip = |limit, value, bound| {
            Err(Trip::Limit(Violation { limit, source: Source::Measured, axis: None, value, bound, time_s }))
        };
        if f_sustained > l.contact_force_n {
            return trip(Limit::ContactForce, f_sustained, l.contact_force_n);
        }
        if t_sustained > l.contact_torque_nm {
            return trip(Limit::ContactTorque, t_sustained, l.contact_torque_nm);
        }
        if v > l.tcp_speed_m_s {
            return trip(Limit::TcpSpeed, v, l.tcp_speed_m_s);
        }
        if w > l.tcp_angular_speed_rad_s {
            return trip(Limit::TcpAngularSpeed, w, l.tcp_angular_speed_rad_s);
        }
        if box_m > l.workspace_m {
            return trip(Limit::Workspace, box_m, l.workspace_m);
        }
        Ok(())
    }

    /// A policy's raw output F_df: finite (its size is judged after the filter).
    pub fn check_policy_output(&self, a: &Wrench, time_s: f64) -> Result<(), Violation> {
        match first_nonfinite(a) {
            Some(axis) => Err(nonfinite(Source::Policy, Some(axis), time_s)),
            None => Ok(()),
        }
    }

    /// The command and its resolved feed-forward: finite, impedance in range, F_ff within limits.
    pub fn check_command(
        &mut self,
        cmd: &Command,
        feed_forward: &Wrench,
        ff_source: Source,
        time_s: f64,
    ) -> Result<(), Violation> {
        let finite = cmd.pose.translation.vector.iter().all(|x| x.is_finite())
            && cmd.pose.rotation.coords.iter().all(|x| x.is_finite())
            && cmd.twist.iter().chain(cmd.acceleration.iter()).all(|x| x.is_finite());
        if !finite {
            return Err(nonfinite(Source::Primitive, None, time_s));
        }
        let l = &self.limits;
        check_matrix(&cmd.stiffness, &l.stiffness, Limit::Stiffness, time_s)?;
        check_matrix(&cmd.damping, &l.damping, Limit::Damping, time_s)?;
        if let Some(axis) = first_nonfinite(feed_forward) {
            return Err(nonfinite(ff_source, Some(axis), time_s));
        }
        max6(&mut self.peaks.stiffness, |i| cmd.stiffness[(i, i)]);
        max6(&mut self.peaks.damping, |i| cmd.damping[(i, i)]);
        max6(&mut self.peaks.feed_forward, |i| feed_forward[i]);
        per_axis(feed_forward, &l.feed_forward, Limit::FeedForward, ff_source, time_s)
    }

    /// The whole commanded wrench in the TCP frame: finite and within limits.
    pub fn check_wrench(&mut self, wrench_tcp: &Wrench, time_s: f64) -> Result<(), Violation> {
        if let Some(axis) = first_nonfinite(wrench_tcp) {
            return Err(nonfinite(Source::ControlLaw, Some(axis), time_s));
        }
        max6(&mut self.peaks.wrench, |i| wrench_tcp[i]);
        per_axis(wrench_tcp, &self.limits.wrench, Limit::Wrench, Source::ControlLaw, time_s)
    }

    /// Clamps a commanded wrench (TCP frame) to the limits, axis by axis; non-finite entries
    /// become 0. The last guard: whatever happened before, nothing larger is sent. Returns
    /// whether anything changed.
    pub fn saturate(&self, wrench_tcp: &mut Wrench) -> bool {
        let mut changed = false;
        for (x, b) in wrench_tcp.iter_mut().zip(self.limits.wrench.iter()) {
            let y = if x.is_finite() { x.clamp(-b, *b) } else { 0.0 };
            if y != *x || !x.is_finite() {
                changed = true;
                *x = y;
            }
        }
        changed
    }
}

fn nonfinite(source: Source, axis: Option<u8>, time_s: f64) -> Violation {
    Violation { limit: Limit::NonFinite, source, axis, value: f64::NAN, bound: 0.0, time_s }
}

fn per_axis(
    v: &Wrench,
    bound: &[f64; 6],
    limit: Limit,
    source: Source,
    time_s: f64,
) -> Result<(), Violation> {
    for i in 0..6 {
        if v[i].abs() > bound[i] {
            return Err(Violation {
                limit,
                source,
                axis: Some(i as u8),
                value: v[i],
                bound: bound[i],
                time_s,
            });
        }
    }
    Ok(())
}

/// K or D: every entry finite, the diagonal within [0, bound], off-diagonal entries no larger
/// than the larger bound of their row and column.
fn check_matrix(m: &Matrix6<f64>, bound: &[f64; 6], limit: Limit, time_s: f64) -> Result<(), Violation> {
    for r in 0..6 {
        for c in 0..6 {
            let x = m[(r, c)];
            let b = if r == c { bound[r] } else { bound[r].max(bound[c]) };
            let bad = !x.is_finite() || x.abs() > b || (r == c && x < 0.0);
            if bad {
                let (limit, value) = if x.is_finite() { (limit, x) } else { (Limit::NonFinite, f64::NAN) };
                return Err(Violation {
                    limit,
                    source: Source::Primitive,
                    axis: Some(r as u8),
                    value,
                    bound: if x < 0.0 { 0.0 } else { b },
                    time_s,
                });
            }
        }
    }
    Ok(())
}
