//! Force-based state detection for insertion (the reference skill's "mode 1"): from the
//! external wrench and the motion along the hole axis, decide whether the peg is sliding into the
//! hole, resting (stuck) on the lip, or free (no contact). Shared by the `expert_insert`
//! primitive and the `expert` policy backend; allocation-free.

/// What the detector believes the peg is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InsertState {
    /// No contact force: the peg is in the air (or bouncing between impacts).
    Free,
    /// In contact, not going in: resting or jammed on the lip; search.
    Stuck,
    /// The peg is inside the hole or moving into it: push straight in.
    Sliding,
}

/// Thresholds of the detector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetectorConfig {
    /// Depth beyond which the peg is inside the hole [m].
    pub engage_depth_m: f64,
    /// Speed into the hole that counts as sliding in [m/s].
    pub engage_speed_m_s: f64,
    /// Axial contact force above which the peg touches [N] (the reference's F_ext_contact).
    pub contact_force_n: f64,
    /// Time constant of the low-pass on the axial force and speed [s].
    pub filter_s: f64,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        Self { engage_depth_m: 0.001, engage_speed_m_s: 0.004, contact_force_n: 3.0, filter_s: 0.02 }
    }
}

/// The detector: filtered axial force and speed, and the deepest depth seen.
#[derive(Clone, Copy, Debug)]
pub struct StateDetector {
    config: DetectorConfig,
    force: f64,
    speed: f64,
    max_depth: f64,
    state: InsertState,
    started: bool,
}

impl StateDetector {
    /// A detector.
    pub fn new(config: DetectorConfig) -> Self {
        Self {
            config,
            force: 0.0,
            speed: 0.0,
            max_depth: f64::NEG_INFINITY,
            state: InsertState::Free,
            started: false,
        }
    }

    /// Forgets the history (start of a primitive or a trial).
    pub fn reset(&mut self) {
        *self = Self::new(self.config);
    }

    /// One sample: `pushback_n` the axial contact force (positive when the hole pushes the peg
    /// back, i.e. -F_ext z in the TCP frame), `speed_m_s` the speed into the hole, `depth_m` the
    /// depth, `dt_s` the time since the last sample.
    pub fn update(&mut self, pushback_n: f64, speed_m_s: f64, depth_m: f64, dt_s: f64) -> InsertState {
        let a = if self.started { (dt_s / self.config.filter_s.max(dt_s)).clamp(0.0, 1.0) } else { 1.0 };
        self.started = true;
        self.force += a * (pushback_n - self.force);
        self.speed += a * (speed_m_s - self.speed);
        self.max_depth = self.max_depth.max(depth_m);
        let c = &self.config;
        self.state = if depth_m > c.engage_depth_m || (self.speed > c.engage_speed_m_s && depth_m > 0.0) {
            InsertState::Sliding
        } else if self.force > c.contact_force_n {
            InsertState::Stuck
        } else {
            InsertState::Free
        };
        self.state
    }

    /// The latest state.
    pub fn state(&self) -> InsertState {
        self.state
    }

    /// The filtered axial contact force [N].
    pub fn force(&self) -> f64 {
        self.force
    }

    /// The deepest depth seen since the reset [m].
    pub fn max_depth(&self) -> f64 {
        self.max_depth
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classifies_free_stuck_and_sliding() {
        let mut d = StateDetector::new(DetectorConfig::default());
        assert_eq!(d.update(0.0, 0.0, -0.001, 0.001), InsertState::Free);
        for _ in 0..100 {
            d.update(10.0, 0.0, 0.0, 0.001);
        }
        assert_eq!(d.state(), InsertState::Stuck);
        assert_eq!(d.update(2.0, 0.01, 0.0015, 0.001), InsertState::Sliding);
        assert!(d.max_depth() >= 0.0015);
    }

    #[test]
    fn a_bouncing_peg_is_in_contact_on_average() {
        // Single-tick impacts of 90 N every 11 ticks average to about 8 N: stuck, not free.
        let mut d = StateDetector::new(DetectorConfig::default());
        for k in 0..1000 {
            let f = if k % 11 == 0 { 90.0 } else { 0.0 };
            d.update(f, 0.0, -0.0001, 0.001);
        }
        assert!(d.force() > 3.0, "{}", d.force());
        assert_eq!(d.state(), InsertState::Stuck);
    }
}
