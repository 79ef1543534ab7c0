//! The 18-value observation o of the paper and the history that supplies o_prev.

use crate::spatial::{Twist, Wrench};

/// Observation width: external wrench, internal wrench, TCP twist.
pub const OBSERVATION_LEN: usize = 18;
/// How far back o_prev lies, in 1 ms ticks. The released code sends buffer[-1] and buffer[-7].
pub const PREVIOUS_OFFSET: usize = 6;

/// Policy input: o_curr (18) then o_prev (18), as f32.
pub type PolicyInput = [f32; 2 * OBSERVATION_LEN];

/// One observation, in the order of the released code: f_ext xyz [N], tau_ext xyz [Nm] (TCP
/// frame), f_in xyz [N], tau_in xyz [Nm] (TCP frame), v xyz [m/s], omega xyz [rad/s] (base frame).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Observation(pub [f64; OBSERVATION_LEN]);

impl Observation {
    /// Assembles an observation from its three parts.
    pub fn new(external: &Wrench, internal: &Wrench, twist: &Twist) -> Self {
        let mut v = [0.0; OBSERVATION_LEN];
        v[0..6].copy_from_slice(external.as_slice());
        v[6..12].copy_from_slice(internal.as_slice());
        v[12..18].copy_from_slice(twist.as_slice());
        Self(v)
    }

    /// External wrench F_ext.
    pub fn external_wrench(&self) -> Wrench {
        Wrench::from_column_slice(&self.0[0..6])
    }

    /// Internal wrench F_in.
    pub fn internal_wrench(&self) -> Wrench {
        Wrench::from_column_slice(&self.0[6..12])
    }

    /// TCP twist.
    pub fn twist(&self) -> Twist {
        Twist::from_column_slice(&self.0[12..18])
    }

    /// Whether every value is finite.
    pub fn is_finite(&self) -> bool {
        self.0.iter().all(|v| v.is_finite())
    }
}

/// Values of a pose in the nominal hole frame: position xyz [m], then rotation vector xyz [rad].
pub const POSE_LEN: usize = 6;

/// The TCP pose in the task's nominal hole frame (what the robot believes), position [m] then
/// rotation vector [rad]: not in the paper's observation; a model may take it as an extra input.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct HolePose(pub [f64; POSE_LEN]);

/// A fixed ring of the last `PREVIOUS_OFFSET + 1` samples. Before the ring has filled, the
/// oldest available sample stands in for the previous one (the released data buffer does the
/// same by starting full of the first sample).
#[derive(Clone, Debug, Default)]
pub struct History<T: Copy + Default> {
    ring: [T; PREVIOUS_OFFSET + 1],
    len: usize,
    head: usize,
}

/// The observations that supply o_curr and o_prev.
pub type ObservationHistory = History<Observation>;

impl<T: Copy + Default> History<T> {
    /// Forgets everything (start of a trial).
    pub fn clear(&mut self) {
        self.len = 0;
        self.head = 0;
    }

    /// Adds the newest sample.
    pub fn push(&mut self, o: T) {
        self.head = (self.head + 1) % self.ring.len();
        self.ring[self.head] = o;
        self.len = (self.len + 1).min(self.ring.len());
    }

    /// The newest sample.
    pub fn current(&self) -> T {
        self.ring[self.head]
    }

    /// The sample `PREVIOUS_OFFSET` ticks before the newest.
    pub fn previous(&self) -> T {
        let back = (self.len.max(1) - 1).min(PREVIOUS_OFFSET);
        let n = self.ring.len();
        self.ring[(self.head + n - back) % n]
    }
}

impl History<Observation> {
    /// The policy input (o_curr, o_prev) as f32.
    pub fn policy_input(&self) -> PolicyInput {
        let mut x = [0.0f32; 2 * OBSERVATION_LEN];
        let (c, p) = (self.current(), self.previous());
        for i in 0..OBSERVATION_LEN {
            x[i] = c.0[i] as f32;
            x[OBSERVATION_LEN + i] = p.0[i] as f32;
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs(v: f64) -> Observation {
        Observation([v; OBSERVATION_LEN])
    }

    #[test]
    fn previous_is_six_ticks_back() {
        let mut h = ObservationHistory::default();
        for i in 0..20 {
            h.push(obs(i as f64));
        }
        assert_eq!(h.current().0[0], 19.0);
        assert_eq!(h.previous().0[0], 13.0);
        let x = h.policy_input();
        assert_eq!(x[0], 19.0);
        assert_eq!(x[18], 13.0);
    }

    #[test]
    fn previous_before_the_ring_fills_is_the_oldest() {
        let mut h = ObservationHistory::default();
        h.push(obs(1.0));
        assert_eq!(h.previous().0[0], 1.0);
        h.push(obs(2.0));
        h.push(obs(3.0));
        assert_eq!(h.previous().0[0], 1.0);
    }
}
