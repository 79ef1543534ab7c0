//! `expert_insert`: the reference skill's insertion phases with state detection (MIOS
//! "FFInsertion", phases p2 wiggle and p3 push-insert, mode 1). While the detector says the peg
//! rests or jams on the lip, it searches with an oscillating feed-forward wrench (search_a,
//! search_f, search_phi) on top of the push, under the search stiffness; once the peg slides in
//! it pushes straight in under the insertion stiffness. A peg that stays stuck for `stuck_time_s`
//! is lifted by `lift_m` and re-centred on the nominal hole axis before the search resumes.

use crate::factory::SkillFactory;
use crate::impedance;
use crate::motion::{in_hole, still};
use crate::state::{self, DetectorConfig, InsertState, SearchMode, StateDetector};
use std::f64::consts::{FRAC_PI_2, TAU};
use tacdiff_core::command::Command;
use tacdiff_core::nalgebra::Vector3;
use tacdiff_core::params::{Param, ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::primitive::{Primitive, Status, TickContext};
use tacdiff_core::spatial::{Pose, Wrench, damping_for, diagonal6};

/// The reference skill's search oscillation (see [`search_wrench`]): amplitude per axis.
pub const SEARCH_AMPLITUDE: Param<[f64; 6]> = Param::vector(
    "search_amplitude",
    "N, Nm",
    &[3.0, 3.0, 0.0, 0.3, 0.3, 0.0],
    0.0,
    100.0,
    "search: feed-forward oscillation amplitude per axis, TCP frame (search_a)",
);
/// Frequency per axis of the search oscillation.
pub const SEARCH_FREQUENCY: Param<[f64; 6]> = Param::vector(
    "search_frequency_hz",
    "Hz",
    &[1.2, 1.2, 0.0, 1.2, 1.2, 0.0],
    0.0,
    20.0,
    "search: oscillation frequency per axis (search_f)",
);
/// Phase per axis of the search oscillation.
pub const SEARCH_PHASE: Param<[f64; 6]> = Param::vector(
    "search_phase_rad",
    "rad",
    &[0.0, FRAC_PI_2, 0.0, 0.0, FRAC_PI_2, 0.0],
    -7.0,
    7.0,
    "search: oscillation phase per axis (search_phi)",
);

const PUSH: Param<f64> =
    Param::scalar("push_n", "N", 10.0, 0.0, 100.0, "constant push along the TCP z axis (f_push)");
const DEPTH: Param<f64> =
    Param::scalar("depth_m", "m", 0.02, 0.0, 1.0, "success at this depth along the nominal hole axis");
/// Stiffness during the search.
pub const SEARCH_STIFFNESS: Param<[f64; 6]> = Param::vector(
    "search_stiffness",
    "N/m, Nm/rad",
    &[500.0, 500.0, 0.0, 50.0, 50.0, 50.0],
    0.0,
    1e5,
    "search: Cartesian stiffness K about the nominal hole axis",
);
const INSERT_STIFFNESS: Param<[f64; 6]> = Param::vector(
    "insert_stiffness",
    "N/m, Nm/rad",
    &[500.0, 500.0, 0.0, 800.0, 800.0, 800.0],
    0.0,
    1e5,
    "insertion (peg sliding in): Cartesian stiffness K",
);
const AXIAL_DAMPING: Param<f64> = Param::scalar(
    "axial_damping_n_s_m",
    "N s/m",
    40.0,
    0.0,
    1e4,
    "damping along the hole axis, where K is zero (stops the peg hopping on the lip)",
);
const CENTRE: Param<bool> = Param::flag(
    "centre",
    true,
    "lateral set-point on the nominal hole axis (true) or where the peg is at the start (false)",
);
const STUCK_TIME: Param<f64> = Param::scalar(
    "stuck_time_s",
    "s",
    0.0,
    0.0,
    100.0,
    "lift and re-centre after this long stuck without progress (0: never)",
);
const CENTRING_FORCE: Param<f64> = Param::scalar(
    "centring_force_n",
    "N",
    0.0,
    0.0,
    100.0,
    "search: lateral feed-forward pushing away from the contact's centre of pressure (re-centre)",
);
const CENTRING_RADIUS: Param<f64> = Param::scalar(
    "centring_radius_m",
    "m",
    0.005,
    1e-4,
    0.1,
    "search: centre-of-pressure offset at which the re-centring force saturates",
);
const CENTRING_FILTER: Param<f64> = Param::scalar(
    "centring_filter_s",
    "s",
    0.1,
    0.0,
    10.0,
    "search: time constant of the low-pass on F_ext for the centre of pressure (a rocking peg flips it)",
);
const LIFT: Param<f64> = Param::scalar("lift_m", "m", 0.002, 0.0, 0.05, "lift height for a re-centre");
const LIFT_TIME: Param<f64> = Param::scalar("lift_time_s", "s", 0.3, 0.01, 10.0, "duration of a lift");
const LIFT_STIFFNESS: Param<f64> =
    Param::scalar("lift_stiffness_n_m", "N/m", 2000.0, 0.0, 1e5, "stiffness along the axis while lifting");

const PARAMS: &[ParamSpec] = &[
    PUSH.spec(),
    DEPTH.spec(),
    SEARCH_AMPLITUDE.spec(),
    SEARCH_FREQUENCY.spec(),
    SEARCH_PHASE.spec(),
    SEARCH_STIFFNESS.spec(),
    INSERT_STIFFNESS.spec(),
    impedance::DAMPING_RATIO.spec(),
    AXIAL_DAMPING.spec(),
    CENTRE.spec(),
    state::MODE.spec(),
    state::ENGAGE_DEPTH.spec(),
    state::ENGAGE_SPEED.spec(),
    state::CONTACT_FORCE.spec(),
    STUCK_TIME.spec(),
    CENTRING_FORCE.spec(),
    CENTRING_RADIUS.spec(),
    CENTRING_FILTER.spec(),
    LIFT.spec(),
    LIFT_TIME.spec(),
    LIFT_STIFFNESS.spec(),
];

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    Search,
    Insert,
    Lift,
}

/// The expert-insert primitive.
pub struct ExpertInsert {
    push: f64,
    depth: f64,
    amplitude: [f64; 6],
    frequency: [f64; 6],
    phase: [f64; 6],
    search_k: [f64; 6],
    insert_k: [f64; 6],
    zeta: f64,
    axial_d: f64,
    centre: bool,
    mode: SearchMode,
    stuck_time: f64,
    lift: f64,
    lift_time: f64,
    lift_k: f64,
    centring: f64,
    centring_r: f64,
    centring_tau: f64,
    wrench_lp: [f64; 6],
    detector: StateDetector,
    anchor: Pose,
    started_s: f64,
    search_clock: f64,
    progress_s: f64,
    progress_depth: f64,
    lift_started_s: f64,
    current: Phase,
}

/// The primitive's name in trees.
pub const NAME: &str = "expert_insert";

pub(crate) fn factory() -> SkillFactory {
    SkillFactory::new(
        NAME,
        "search (oscillating feed-forward wrench) while stuck on the lip, push straight in once the peg slides in; force-based state detection (reference phases p2 + p3)",
        PARAMS,
        |p: &Params| {
            Ok(Box::new(ExpertInsert {
                push: p.get(PUSH),
                depth: p.get(DEPTH),
                amplitude: p.get(SEARCH_AMPLITUDE),
                frequency: p.get(SEARCH_FREQUENCY),
                phase: p.get(SEARCH_PHASE),
                search_k: p.get(SEARCH_STIFFNESS),
                insert_k: p.get(INSERT_STIFFNESS),
                zeta: p.get(impedance::DAMPING_RATIO),
                axial_d: p.get(AXIAL_DAMPING),
                centre: p.get(CENTRE),
                mode: p.get(state::MODE),
                stuck_time: p.get(STUCK_TIME),
                lift: p.get(LIFT),
                lift_time: p.get(LIFT_TIME),
                lift_k: p.get(LIFT_STIFFNESS),
                centring: p.get(CENTRING_FORCE),
                centring_r: p.get(CENTRING_RADIUS),
                centring_tau: p.get(CENTRING_FILTER),
                wrench_lp: [0.0; 6],
                detector: StateDetector::new(DetectorConfig::read(p)),
                anchor: Pose::identity(),
                started_s: 0.0,
                search_clock: 0.0,
                progress_s: 0.0,
                progress_depth: 0.0,
                lift_started_s: 0.0,
                current: Phase::Search,
            }))
        },
    )
}

/// The search wrench at search time `t` [s]: per axis a sin(2 pi f t + phi).
pub fn search_wrench(amplitude: &[f64; 6], frequency: &[f64; 6], phase: &[f64; 6], t: f64) -> [f64; 6] {
    let mut w = [0.0; 6];
    for (i, wi) in w.iter_mut().enumerate() {
        *wi = amplitude[i] * (TAU * frequency[i] * t + phase[i]).sin();
    }
    w
}

/// Lateral force [N] (TCP x, y) pushing the peg away from the centre of pressure of the contact
/// on its bottom face, from F_ext (observation values 0..6, TCP frame): with the face at z = 0
/// of the TCP frame, tau = r x f gives the centre of pressure (x, y) = (-tau_y, tau_x) / f_z. A
/// peg resting partly on the lip is supported on the lip's side, so pushing away from the support
/// slides it over the hole. The force grows linearly up to `force` at an offset `radius` [m].
pub fn centring_wrench(obs: &[f64], force: f64, radius: f64) -> [f64; 2] {
    let fz = obs[2];
    if force <= 0.0 || fz > -1.0 {
        return [0.0, 0.0];
    }
    let (cx, cy) = (-obs[4] / fz, obs[3] / fz);
    let r = (cx * cx + cy * cy).sqrt();
    let s = force / r.max(radius);
    [-cx * s, -cy * s]
}

impl ExpertInsert {
    fn set_gains(&self, cmd: &mut Command, k: &[f64; 6], axial_d: f64) {
        cmd.stiffness = diagonal6(k);
        cmd.damping = damping_for(&cmd.stiffness, self.zeta);
        if cmd.damping[(2, 2)] < axial_d {
            cmd.damping[(2, 2)] = axial_d;
        }
    }
}

impl Primitive for ExpertInsert {
    fn start(&mut self, ctx: &TickContext<'_>) -> Result<(), PluginError> {
        self.anchor = if self.centre {
            in_hole(ctx.hole, Vector3::new(0.0, 0.0, self.depth))
        } else {
            Pose::from_parts(ctx.state.pose.translation, ctx.hole.rotation)
        };
        self.started_s = ctx.time_s;
        self.search_clock = 0.0;
        self.progress_s = ctx.time_s;
        self.progress_depth = ctx.depth_m;
        self.detector.reset();
        self.wrench_lp = [0.0; 6];
        self.current = Phase::Search;
        Ok(())
    }

    fn tick(&mut self, ctx: &TickContext<'_>, cmd: &mut Command) -> Result<Status, PluginError> {
        if ctx.depth_m >= self.depth {
            still(cmd, self.anchor, Wrench::new(0.0, 0.0, self.push, 0.0, 0.0, 0.0));
            self.set_gains(cmd, &self.insert_k, self.axial_d);
            return Ok(Status::Success);
        }
        // Speed into the hole: the twist is in the base frame, the hole axis is the hole's z.
        let axis = ctx.hole.rotation * Vector3::z();
        let v = ctx.state.twist.fixed_rows::<3>(0);
        let speed = axis.dot(&Vector3::new(v[0], v[1], v[2]));
        let pushback = -ctx.observation.0[2];
        let state = self.detector.update(pushback, speed, ctx.depth_m, ctx.dt_s);
        let a = (ctx.dt_s / self.centring_tau.max(ctx.dt_s)).clamp(0.0, 1.0);
        for (lp, o) in self.wrench_lp.iter_mut().zip(&ctx.observation.0[..6]) {
            *lp += a * (o - *lp);
        }
        if ctx.depth_m > self.progress_depth + 0.0005 {
            self.progress_depth = ctx.depth_m;
            self.progress_s = ctx.time_s;
        }
        self.current = match self.current {
            Phase::Lift if ctx.time_s - self.lift_started_s < self.lift_time => Phase::Lift,
            Phase::Lift => {
                self.progress_s = ctx.time_s;
                self.progress_depth = ctx.depth_m;
                Phase::Search
            }
            _ if self.mode == SearchMode::Blind => Phase::Search,
            _ if state == InsertState::Sliding => Phase::Insert,
            _ if self.stuck_time > 0.0 && ctx.time_s - self.progress_s > self.stuck_time => {
                self.lift_started_s = ctx.time_s;
                Phase::Lift
            }
            _ => Phase::Search,
        };
        match self.current {
            Phase::Insert => {
                still(cmd, self.anchor, Wrench::new(0.0, 0.0, self.push, 0.0, 0.0, 0.0));
                self.set_gains(cmd, &self.insert_k, self.axial_d);
            }
            Phase::Search => {
                self.search_clock += ctx.dt_s;
                let mut w = search_wrench(&self.amplitude, &self.frequency, &self.phase, self.search_clock);
                w[2] += self.push;
                let c = centring_wrench(&self.wrench_lp, self.centring, self.centring_r);
                w[0] += c[0];
                w[1] += c[1];
                still(cmd, self.anchor, Wrench::from(w));
                self.set_gains(cmd, &self.search_k, self.axial_d);
            }
            Phase::Lift => {
                // Up by `lift` above the entry, on the axis, stiff along it; no push.
                let up = in_hole(ctx.hole, Vector3::new(0.0, 0.0, -self.lift));
                let pose = Pose::from_parts(up.translation, self.anchor.rotation);
                still(cmd, pose, Wrench::zeros());
                let mut k = self.insert_k;
                k[2] = self.lift_k;
                self.set_gains(cmd, &k, self.axial_d);
            }
        }
        Ok(Status::Running)
    }
}
