//! The expert skill as a policy backend (`policy: {backend: expert}`), so that a tree using
//! `policy_insert` can swap the expert and a diffusion backend by one value.
//!
//! Each call maps the 36 observation values (o_curr, o_prev) to a feed-forward wrench F_df in the
//! TCP frame: the push along the TCP z axis plus, while the peg rests or jams on the lip, the
//! search wiggle `a sin(2 pi f t + phi)` (the reference's search_a, search_f, search_phi). The
//! state comes from the observation history alone (no depth, no pose): the axial contact force
//! -F_ext z, and a depth estimate integrated from the twist along `hole_axis` since the first
//! contact ([`tacdiff_skills::state::StateDetector`]). An internal clock advances by 1 / `rate_hz`
//! per call; set it to the task's `policy.rate_hz`.

use tacdiff_core::observation::PolicyInput;
use tacdiff_core::params::{Param, ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::policy::{Policy, PolicyFactory, PolicyOutput};
use tacdiff_skills::state::{self, DetectorConfig, InsertState, SearchMode, StateDetector};
use tacdiff_skills::{SEARCH_AMPLITUDE, SEARCH_FREQUENCY, SEARCH_PHASE, search_wrench};

const RATE: Param<f64> = Param::scalar(
    "rate_hz",
    "Hz",
    1000.0,
    1.0,
    10000.0,
    "calls per second (the task's policy.rate_hz): the clock step",
);
const PUSH: Param<f64> = Param::scalar("push_n", "N", 10.0, 0.0, 100.0, "push along the TCP z axis (f_push)");
const HOLE_AXIS: Param<[f64; 3]> = Param::vector(
    "hole_axis",
    "1",
    &[0.0, 0.0, -1.0],
    -1.0,
    1.0,
    "direction into the hole in the base frame (the twist's frame); default: a hole in a table",
);
const ENGAGE_DEPTH: Param<f64> =
    state::ENGAGE_DEPTH.with_doc("estimated depth past the first contact that counts as in the hole");
const ENGAGE_SPEED: Param<f64> =
    state::ENGAGE_SPEED.with_doc("speed into the hole that counts as sliding in");
const CONTACT_FORCE: Param<f64> =
    state::CONTACT_FORCE.with_doc("axial contact force above which the peg touches");

/// Parameters of the backend.
pub const PARAMS: &[ParamSpec] = &[
    RATE.spec(),
    PUSH.spec(),
    SEARCH_AMPLITUDE.spec(),
    SEARCH_FREQUENCY.spec(),
    SEARCH_PHASE.spec(),
    HOLE_AXIS.spec(),
    ENGAGE_DEPTH.spec(),
    ENGAGE_SPEED.spec(),
    CONTACT_FORCE.spec(),
    state::MODE.with_doc("blind: search all the time; detect: state detection").spec(),
];

/// The `expert` backend.
#[derive(Clone, Copy, Debug, Default)]
pub struct ExpertPolicyFactory;

impl PolicyFactory for ExpertPolicyFactory {
    fn name(&self) -> &str {
        "expert"
    }
    fn description(&self) -> &str {
        "the expert skill's wiggle + push law with force-based state detection over the observation history"
    }
    fn params(&self) -> &[ParamSpec] {
        PARAMS
    }
    fn create(&self, params: &Params) -> Result<Box<dyn Policy>, PluginError> {
        Ok(Box::new(ExpertPolicy::new(params)))
    }
}

/// The expert policy.
#[derive(Clone, Debug)]
pub struct ExpertPolicy {
    dt: f64,
    push: f64,
    amplitude: [f64; 6],
    frequency: [f64; 6],
    phase: [f64; 6],
    axis: [f64; 3],
    mode: SearchMode,
    detector: StateDetector,
    clock: f64,
    search_clock: f64,
    depth: f64,
    touched: bool,
    contact_n: f64,
}

impl ExpertPolicy {
    /// A policy from checked parameters (defaults filled in).
    pub fn new(params: &Params) -> Self {
        let mut p = params.clone();
        p.fill_defaults(PARAMS);
        let a = p.get(HOLE_AXIS);
        let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt().max(1e-9);
        Self {
            dt: 1.0 / p.get(RATE),
            push: p.get(PUSH),
            amplitude: p.get(SEARCH_AMPLITUDE),
            frequency: p.get(SEARCH_FREQUENCY),
            phase: p.get(SEARCH_PHASE),
            axis: [a[0] / n, a[1] / n, a[2] / n],
            mode: p.get(state::MODE),
            detector: StateDetector::new(DetectorConfig::read(&p)),
            clock: 0.0,
            search_clock: 0.0,
            depth: 0.0,
            touched: false,
            contact_n: p.get(state::CONTACT_FORCE),
        }
    }

    /// The internal clock [s].
    pub fn clock_s(&self) -> f64 {
        self.clock
    }

    /// The latest detected state.
    pub fn state(&self) -> InsertState {
        self.detector.state()
    }
}

impl Policy for ExpertPolicy {
    fn reset(&mut self, _seed: u64) {
        self.detector.reset();
        self.clock = 0.0;
        self.search_clock = 0.0;
        self.depth = 0.0;
        self.touched = false;
    }

    fn act(&mut self, input: &PolicyInput) -> Result<PolicyOutput, PluginError> {
        let pushback = -f64::from(input[2]);
        let v = [f64::from(input[12]), f64::from(input[13]), f64::from(input[14])];
        let speed = v[0] * self.axis[0] + v[1] * self.axis[1] + v[2] * self.axis[2];
        self.clock += self.dt;
        if !self.touched && pushback > self.contact_n {
            self.touched = true;
        }
        if self.touched {
            self.depth += speed * self.dt;
        }
        // Before the first contact the estimate has no origin: report it as just above.
        let depth = if self.touched { self.depth } else { -1.0 };
        let state = self.detector.update(pushback, speed, depth, self.dt);
        let search = self.mode == SearchMode::Blind || state != InsertState::Sliding;
        let mut w = [0.0; 6];
        if search {
            self.search_clock += self.dt;
            w = search_wrench(&self.amplitude, &self.frequency, &self.phase, self.search_clock);
        }
        w[2] += self.push;
        Ok([w[0] as f32, w[1] as f32, w[2] as f32, w[3] as f32, w[4] as f32, w[5] as f32])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(fz: f32, vz: f32) -> PolicyInput {
        let mut x = [0.0f32; 36];
        x[2] = fz;
        x[14] = vz;
        x[20] = fz;
        x[32] = vz;
        x
    }

    #[test]
    fn wiggles_when_stuck_and_pushes_when_sliding() {
        let mut p = ExpertPolicy::new(&Params::default());
        p.reset(0);
        let mut lateral = 0.0f32;
        for _ in 0..500 {
            let a = p.act(&input(-10.0, 0.0)).expect("act");
            lateral = lateral.max(a[0].abs());
            assert!((a[2] - 10.0).abs() < 1e-4);
        }
        assert!(lateral > 1.0, "no search while stuck: {lateral}");
        assert_eq!(p.state(), InsertState::Stuck);
        // Sliding in: 10 mm/s into the hole (base -z) for 0.2 s.
        for _ in 0..200 {
            p.act(&input(-1.0, -0.01)).expect("act");
        }
        assert_eq!(p.state(), InsertState::Sliding);
        let a = p.act(&input(-1.0, -0.01)).expect("act");
        assert_eq!(a[0], 0.0);
        assert!((p.clock_s() - 0.701).abs() < 1e-9);
    }
}
