//! Force-based state detection for insertion (the reference skill's "mode 1"): from the
//! external wrench and the motion along the hole axis, decide whether the peg is sliding into the
//! hole, resting (stuck) on the lip, or free (no contact). Shared by the `expert_insert`
//! primitive and the `expert` policy backend; allocation-free.

use tacdiff_core::params::{Choice, Param, ParamSpec, Params};

/// Default of [`ENGAGE_DEPTH`] [m].
const ENGAGE_DEPTH_M: f64 = 0.001;
/// Default of [`ENGAGE_SPEED`] [m/s].
const ENGAGE_SPEED_M_S: f64 = 0.004;
/// Default of [`CONTACT_FORCE`] [N].
const CONTACT_FORCE_N: f64 = 3.0;
/// Time constant of the detector's low-pass [s] (not a parameter).
const FILTER_S: f64 = 0.02;

/// Depth beyond which the peg is inside the hole.
pub const ENGAGE_DEPTH: Param<f64> = Param::scalar(
    "engage_depth_m",
    "m",
    ENGAGE_DEPTH_M,
    0.0,
    0.1,
    "state detection: deeper than this the peg is in the hole (push straight in)",
);
/// Speed into the hole that counts as sliding in.
pub const ENGAGE_SPEED: Param<f64> = Param::scalar(
    "engage_speed_m_s",
    "m/s",
    ENGAGE_SPEED_M_S,
    0.0,
    1.0,
    "state detection: moving into the hole faster than this counts as sliding in",
);
/// Axial contact force above which the peg touches.
pub const CONTACT_FORCE: Param<f64> = Param::scalar(
    "contact_force_n",
    "N",
    CONTACT_FORCE_N,
    0.0,
    100.0,
    "state detection: axial contact force above which the peg touches (F_ext_contact)",
);
/// The detector's parameters, in this order.
pub const SPECS: &[ParamSpec] = &[ENGAGE_DEPTH.spec(), ENGAGE_SPEED.spec(), CONTACT_FORCE.spec()];

/// Whether a search consults the detector (the reference skill's `mode`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SearchMode {
    /// `blind`: search all the time, no state detection (the released script's mode 0).
    Blind,
    /// `detect`: search while stuck, push straight in once sliding (the reference's mode 1).
    Detect,
}

impl Choice for SearchMode {
    const NAMES: &'static [&'static str] = &["blind", "detect"];
    fn from_index(index: usize) -> Option<Self> {
        [Self::Blind, Self::Detect].get(index).copied()
    }
}

/// The search mode.
pub const MODE: Param<SearchMode> = Param::choice(
    "mode",
    "detect",
    "blind: search all the time (no state detection, the released script's mode 0); detect: state detection (mode 1)",
);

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
        Self {
            engage_depth_m: ENGAGE_DEPTH_M,
            engage_speed_m_s: ENGAGE_SPEED_M_S,
            contact_force_n: CONTACT_FORCE_N,
            filter_s: FILTER_S,
        }
    }
}

impl DetectorConfig {
    /// The thresholds from a component's parameters ([`SPECS`], possibly with other defaults).
    pub fn read(p: &Params) -> Self {
        Self {
            engage_depth_m: p.get(ENGAGE_DEPTH),
            engage_speed_m_s: p.get(ENGAGE_SPEED),
            contact_force_n: p.get(CONTACT_FORCE),
            filter_s: FILTER_S,
        }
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

    #[test]
    fn the_group_defaults_are_the_config_defaults() {
        assert_eq!(DetectorConfig::read(&Params::defaults(SPECS)), DetectorConfig::default());
    }
}
