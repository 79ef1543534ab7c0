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
use tacdiff_core::params::{ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::policy::{Policy, PolicyFactory, PolicyOutput};
use tacdiff_skills::state::{DetectorConfig, InsertState, StateDetector};
use tacdiff_skills::{SEARCH_AMPLITUDE, SEARCH_FREQUENCY, SEARCH_PHASE, search_wrench};

/// Parameters of the backend.
pub const PARAMS: &[ParamSpec] = &[
    ParamSpec::scalar(
        "rate_hz",
        "Hz",
        1000.0,
        1.0,
        10000.0,
        "calls per second (the task's policy.rate_hz): the clock step",
    ),
    ParamSpec::scalar("push_n", "N", 10.0, 0.0, 100.0, "push along the TCP z axis (f_push)"),
    SEARCH_AMPLITUDE,
    SEARCH_FREQUENCY,
    SEARCH_PHASE,
    ParamSpec::vector(
        "hole_axis",
        "1",
        &[0.0, 0.0, -1.0],
        -1.0,
        1.0,
        "direction into the hole in the base frame (the twist's frame); default: a hole in a table",
    ),
    ParamSpec::scalar(
        "engage_depth_m",
        "m",
        0.001,
        0.0,
        0.1,
        "estimated depth past the first contact that counts as in the hole",
    ),
    ParamSpec::scalar(
        "engage_speed_m_s",
        "m/s",
        0.004,
        0.0,
        1.0,
        "speed into the hole that counts as sliding in",
    ),
    ParamSpec::scalar(
        "contact_force_n",
        "N",
        3.0,
        0.0,
        100.0,
        "axial contact force above which the peg touches",
    ),
    ParamSpec::integer("mode", 1, 0.0, 1.0, "0: search all the time; 1: state detection"),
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
    mode: i64,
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
        let a = p.vector::<3>("hole_axis");
        let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt().max(1e-9);
        Self {
            dt: 1.0 / p.scalar("rate_hz"),
            push: p.scalar("push_n"),
            amplitude: p.vector::<6>("search_amplitude"),
            frequency: p.vector::<6>("search_frequency_hz"),
            phase: p.vector::<6>("search_phase_rad"),
            axis: [a[0] / n, a[1] / n, a[2] / n],
            mode: p.integer("mode"),
            detector: StateDetector::new(DetectorConfig {
                engage_depth_m: p.scalar("engage_depth_m"),
                engage_speed_m_s: p.scalar("engage_speed_m_s"),
                contact_force_n: p.scalar("contact_force_n"),
                filter_s: 0.02,
            }),
            clock: 0.0,
            search_clock: 0.0,
            depth: 0.0,
            touched: false,
            contact_n: p.scalar("contact_force_n"),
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
        let search = self.mode == 0 || state != InsertState::Sliding;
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
