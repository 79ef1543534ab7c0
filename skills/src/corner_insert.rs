//! `corner_insert`: corner-first tilted insertion of a prismatic peg whose hole is perturbed in
//! position and in yaw about its axis. The peg is lifted, shifted towards the hole's centre and
//! tilted about the axis across one face diagonal, so that one corner of its bottom face is the
//! lowest point and lies over the hole whatever the perturbation; pushed down, the corner drops
//! into the hole, and a lateral push slides it into the hole's corner, which registers x and y.
//! The peg is then stood up about that corner, still pushed into the corner, with a low
//! rotational stiffness about the hole axis: the two walls at the corner turn the peg's yaw into
//! the hole's. Finally it is pushed in, compliant laterally and in yaw, and the force-based
//! state detector ([`crate::state`]) switches between two sub-phases: `wiggle` while the peg rests
//! stuck on the lip (an oscillating torque about the hole axis turns a peg whose yaw is still off
//! until it drops in) and `push` while it slides in or is free (straight push, no search).
//!
//! The sub-phases it reports through [`Primitive::phase`] (recorded in the `phase` column): `tilt`
//! (lift, shift and tilt), `drop`, `slide`, `stand`, then `wiggle` / `push`.

use crate::factory::SkillFactory;
use crate::impedance::{self, DampingFloor};
use crate::motion::{floor_damping, in_hole, set_impedance, still};
use crate::state::{self, DetectorConfig, InsertState, StateDetector};
use std::f64::consts::TAU;
use tacdiff_core::command::Command;
use tacdiff_core::nalgebra::{Unit, UnitQuaternion, Vector3};
use tacdiff_core::params::{Param, ParamDefault, ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::primitive::{Primitive, Status, TickContext};
use tacdiff_core::spatial::{Pose, Wrench};

const DEPTH: Param<f64> =
    Param::scalar("depth_m", "m", 0.02, 0.0, 1.0, "success at this depth along the nominal hole axis");
const ALIGN_ONLY: Param<bool> = Param::flag(
    "align_only",
    false,
    "succeed at the end of the stand-up (tilt, drop, slide, stand only), leaving the insertion to the next leaf (a policy)",
);
const CORNER: Param<[f64; 2]> = Param::vector(
    "corner_m",
    "m",
    &[0.0175, 0.0125],
    0.0,
    0.1,
    "the direction (x, y in the TCP frame) the peg tilts down along, towards the leading corner of its bottom face; only the direction counts. For a box profile use its half-sizes swapped, [size_y / 2, size_x / 2]: tilting towards the long faces (measured in doc/expert.md)",
);
/// Shift towards the hole centre before the corner drops.
pub const OFFSET: Param<f64> = Param::scalar(
    "offset_m",
    "m",
    0.0035,
    0.0,
    0.02,
    "shift of the peg towards the hole centre (along -x and -y) before the corner drops",
);
const SHIFT: Param<[f64; 2]> = Param::vector(
    "shift_m",
    "m",
    &[0.0, 0.0],
    0.0,
    0.02,
    "further shift along -x and -y, per axis, on top of offset_m (a thin profile such as the key's needs different ones)",
);
/// Tilt about the axis across the face diagonal.
pub const TILT: Param<f64> =
    Param::scalar("tilt_rad", "rad", 0.16, 0.0, 0.5, "tilt about the axis across the face diagonal");
const LIFT: Param<f64> =
    Param::scalar("lift_m", "m", 0.003, 0.0, 0.05, "lift above the entry while tilting and shifting");
/// Duration of the lift, shift and tilt.
pub const TILT_TIME: Param<f64> =
    Param::scalar("tilt_time_s", "s", 0.6, 0.01, 10.0, "duration of the lift, shift and tilt");
/// Duration of the drop.
pub const DROP_TIME: Param<f64> = Param::scalar(
    "drop_time_s",
    "s",
    0.3,
    0.0,
    10.0,
    "duration of the drop (push only, tilted) before the slide",
);
/// Duration of the slide into the corner.
pub const SLIDE_TIME: Param<f64> =
    Param::scalar("slide_time_s", "s", 1.5, 0.01, 10.0, "duration of the slide into the corner");
const TRAVEL: Param<f64> = Param::scalar(
    "travel_m",
    "m",
    0.0035,
    0.0,
    0.05,
    "the lateral push into the corner turns into a pull beyond this offset from the nominal axis (x and y)",
);
/// Amplitude of the yaw search torque.
pub const YAW_TORQUE: Param<f64> = Param::scalar(
    "yaw_torque_nm",
    "Nm",
    0.05,
    0.0,
    10.0,
    "wiggle (after the stand-up, stuck on the lip): amplitude of an oscillating feed-forward torque about the hole axis (yaw search)",
);
/// Frequency of the yaw search torque.
pub const YAW_FREQUENCY: Param<f64> =
    Param::scalar("yaw_frequency_hz", "Hz", 1.0, 0.0, 20.0, "wiggle: frequency of the yaw search torque");
const ENGAGE_DEPTH: Param<f64> = state::ENGAGE_DEPTH.with_default(ParamDefault::Scalar(0.002)).with_doc(
    "state detection: deeper than this the peg is in the hole (push, no yaw search: a round peg would spin)",
);
const ENGAGE_SPEED: Param<f64> = state::ENGAGE_SPEED
    .with_doc("state detection: moving into the hole faster than this counts as sliding in (push)");
const CONTACT_FORCE: Param<f64> = state::CONTACT_FORCE.with_doc(
    "state detection: axial contact force above which a peg that is not sliding in is stuck (wiggle)",
);
/// Duration of the stand-up.
pub const STAND_TIME: Param<f64> =
    Param::scalar("stand_time_s", "s", 1.5, 0.01, 10.0, "duration of the stand-up about the corner");
/// Push from the stand-up on.
pub const PUSH: Param<f64> =
    Param::scalar("push_n", "N", 10.0, 0.0, 100.0, "push along the TCP z axis from the stand-up on");
/// Push while dropping and sliding.
pub const SLIDE_PUSH: Param<f64> = Param::scalar(
    "slide_push_n",
    "N",
    5.0,
    0.0,
    100.0,
    "push along the TCP z axis while dropping and sliding (low: friction on the lip stays below the lateral push)",
);
/// Lateral force into the corner while sliding and standing up.
pub const CORNER_FORCE: Param<f64> = Param::scalar(
    "corner_force_n",
    "N",
    5.0,
    0.0,
    100.0,
    "lateral feed-forward force along each of +x and +y (into the hole's corner) while sliding and standing up",
);
/// Lateral force into the corner while pushing in.
pub const INSERT_CORNER_FORCE: Param<f64> = Param::scalar(
    "insert_corner_force_n",
    "N",
    1.0,
    0.0,
    100.0,
    "lateral feed-forward force along each of +x and +y while pushing in",
);
const TILT_STIFFNESS: Param<[f64; 6]> = Param::vector(
    "tilt_stiffness",
    "N/m, Nm/rad",
    &[1000.0, 1000.0, 2000.0, 100.0, 100.0, 100.0],
    0.0,
    1e5,
    "stiffness K while lifting, shifting and tilting",
);
const SLIDE_STIFFNESS: Param<[f64; 6]> = Param::vector(
    "slide_stiffness",
    "N/m, Nm/rad",
    &[0.0, 0.0, 0.0, 100.0, 100.0, 0.0],
    0.0,
    1e5,
    "stiffness K while sliding, standing up and pushing in (low about z: yaw compliance)",
);
const ENGAGED_YAW_STIFFNESS: Param<f64> = Param::scalar(
    "engaged_yaw_stiffness",
    "Nm/rad",
    1.0,
    0.0,
    1e4,
    "rotational stiffness about the hole axis once deeper than engage_depth_m (holds a round peg's yaw)",
);
const DAMPING_RATIO: Param<f64> = impedance::DAMPING_RATIO
    .with_default(ParamDefault::Scalar(2.5))
    .with_range(0.0, 10.0)
    .with_doc("damping D = 2 zeta sqrt(K) (per unit mass)");
const MIN_DAMPING: Param<f64> = impedance::MIN_DAMPING.with_default(ParamDefault::Scalar(40.0));
const MIN_ROT_DAMPING: Param<f64> = impedance::MIN_ROT_DAMPING.with_default(ParamDefault::Scalar(0.2));

const PARAMS: &[ParamSpec] = &[
    DEPTH.spec(),
    ALIGN_ONLY.spec(),
    CORNER.spec(),
    OFFSET.spec(),
    SHIFT.spec(),
    TILT.spec(),
    LIFT.spec(),
    TILT_TIME.spec(),
    DROP_TIME.spec(),
    SLIDE_TIME.spec(),
    TRAVEL.spec(),
    YAW_TORQUE.spec(),
    YAW_FREQUENCY.spec(),
    ENGAGE_DEPTH.spec(),
    ENGAGE_SPEED.spec(),
    CONTACT_FORCE.spec(),
    STAND_TIME.spec(),
    PUSH.spec(),
    SLIDE_PUSH.spec(),
    CORNER_FORCE.spec(),
    INSERT_CORNER_FORCE.spec(),
    TILT_STIFFNESS.spec(),
    SLIDE_STIFFNESS.spec(),
    ENGAGED_YAW_STIFFNESS.spec(),
    DAMPING_RATIO.spec(),
    MIN_DAMPING.spec(),
    MIN_ROT_DAMPING.spec(),
];

/// The corner-insert primitive.
pub struct CornerInsert {
    depth: f64,
    corner: [f64; 2],
    offset: f64,
    shift: [f64; 2],
    tilt: f64,
    lift: f64,
    t_tilt: f64,
    t_drop: f64,
    t_slide: f64,
    travel: f64,
    yaw_tau: f64,
    yaw_f: f64,
    engaged: f64,
    engaged_k_yaw: f64,
    t_stand: f64,
    align_only: bool,
    push: f64,
    slide_push: f64,
    fc: f64,
    fc_in: f64,
    k_tilt: [f64; 6],
    k_slide: [f64; 6],
    zeta: f64,
    floor: DampingFloor,
    started_s: f64,
    tilted: UnitQuaternion<f64>,
    upright: UnitQuaternion<f64>,
    detector: StateDetector,
    /// Time spent wiggling [s]: the search torque's clock, so that it resumes where it stopped.
    wiggle_s: f64,
    phase: &'static str,
}

/// The primitive's name in trees.
pub const NAME: &str = "corner_insert";

pub(crate) fn factory() -> SkillFactory {
    SkillFactory::new(
        NAME,
        "corner-first tilted insertion: drop one corner into the hole, slide it into the hole's corner, stand the peg up yaw-compliant, push in",
        PARAMS,
        |p: &Params| {
            Ok(Box::new(CornerInsert {
                depth: p.get(DEPTH),
                align_only: p.get(ALIGN_ONLY),
                corner: p.get(CORNER),
                offset: p.get(OFFSET),
                shift: p.get(SHIFT),
                tilt: p.get(TILT),
                lift: p.get(LIFT),
                t_tilt: p.get(TILT_TIME),
                t_drop: p.get(DROP_TIME),
                t_slide: p.get(SLIDE_TIME),
                travel: p.get(TRAVEL),
                yaw_tau: p.get(YAW_TORQUE),
                yaw_f: p.get(YAW_FREQUENCY),
                engaged: p.get(ENGAGE_DEPTH),
                engaged_k_yaw: p.get(ENGAGED_YAW_STIFFNESS),
                t_stand: p.get(STAND_TIME),
                push: p.get(PUSH),
                slide_push: p.get(SLIDE_PUSH),
                fc: p.get(CORNER_FORCE),
                fc_in: p.get(INSERT_CORNER_FORCE),
                k_tilt: p.get(TILT_STIFFNESS),
                k_slide: p.get(SLIDE_STIFFNESS),
                zeta: p.get(DAMPING_RATIO),
                floor: DampingFloor::read(p),
                started_s: 0.0,
                tilted: UnitQuaternion::identity(),
                upright: UnitQuaternion::identity(),
                detector: StateDetector::new(DetectorConfig::read(p)),
                wiggle_s: 0.0,
                phase: "tilt",
            }))
        },
    )
}

impl CornerInsert {
    fn set_gains(&self, cmd: &mut Command, k: &[f64; 6]) {
        set_impedance(cmd, k, self.zeta);
        floor_damping(cmd, self.floor.translational, self.floor.rotational);
    }
}

impl Primitive for CornerInsert {
    fn start(&mut self, ctx: &TickContext<'_>) -> Result<(), PluginError> {
        self.started_s = ctx.time_s;
        self.upright = ctx.hole.rotation;
        // The corner (a, b) goes down (+z) under a rotation about (b, -a, 0).
        let axis = Unit::new_normalize(Vector3::new(self.corner[1], -self.corner[0], 0.0));
        self.tilted = self.upright * UnitQuaternion::from_axis_angle(&axis, self.tilt);
        self.detector.reset();
        self.wiggle_s = 0.0;
        self.phase = "tilt";
        Ok(())
    }

    fn phase(&self) -> &'static str {
        self.phase
    }

    fn tick(&mut self, ctx: &TickContext<'_>, cmd: &mut Command) -> Result<Status, PluginError> {
        let t = ctx.time_s - self.started_s;
        let xy = ctx.hole.inverse() * ctx.state.pose;
        let (x, y) = (xy.translation.x, xy.translation.y);
        // The detector runs from the start so that its low-pass is settled when it is consulted.
        let axis = ctx.hole.rotation * Vector3::z();
        let v = ctx.state.twist.fixed_rows::<3>(0);
        let speed = axis.dot(&Vector3::new(v[0], v[1], v[2]));
        let state = self.detector.update(-ctx.observation.0[2], speed, ctx.depth_m, ctx.dt_s);
        if ctx.depth_m >= self.depth {
            self.phase = "push";
            let p = in_hole(ctx.hole, Vector3::new(x, y, self.depth));
            still(
                cmd,
                Pose::from_parts(p.translation, self.upright),
                Wrench::new(0.0, 0.0, self.push, 0.0, 0.0, 0.0),
            );
            let mut k = self.k_slide;
            k[5] = self.engaged_k_yaw;
            self.set_gains(cmd, &k);
            return Ok(Status::Success);
        }
        if t < self.t_tilt {
            self.phase = "tilt";
            let p = in_hole(
                ctx.hole,
                Vector3::new(-self.offset - self.shift[0], -self.offset - self.shift[1], -self.lift),
            );
            still(cmd, Pose::from_parts(p.translation, self.tilted), Wrench::zeros());
            self.set_gains(cmd, &self.k_tilt);
            return Ok(Status::Running);
        }
        let t = t - self.t_tilt;
        let p = in_hole(ctx.hole, Vector3::new(x, y, self.depth));
        let t_up = self.t_drop + self.t_slide;
        let (phase, rot, fc, push) = if t < self.t_drop {
            ("drop", self.tilted, 0.0, self.slide_push)
        } else if t < t_up {
            ("slide", self.tilted, self.fc, self.slide_push)
        } else if t < t_up + self.t_stand {
            ("stand", self.tilted.slerp(&self.upright, (t - t_up) / self.t_stand), self.fc, self.push)
        } else if self.align_only {
            // Upright in the hole's corner: hand over with the stand-up's last command.
            still(
                cmd,
                Pose::from_parts(p.translation, self.upright),
                Wrench::new(0.0, 0.0, self.push, 0.0, 0.0, 0.0),
            );
            self.set_gains(cmd, &self.k_slide);
            return Ok(Status::Success);
        } else if state == InsertState::Stuck {
            // Resting on the lip, not going in: search in yaw.
            ("wiggle", self.upright, self.fc_in, self.push)
        } else {
            // Sliding in (or momentarily free of the lip): push straight in.
            ("push", self.upright, self.fc_in, self.push)
        };
        self.phase = phase;
        // Push towards +x, +y up to `travel`, back beyond it (smoothly over 0.5 mm).
        let fx = fc * ((self.travel - x) / 5e-4).clamp(-1.0, 1.0);
        let fy = fc * ((self.travel - y) / 5e-4).clamp(-1.0, 1.0);
        let tz = if phase == "wiggle" {
            self.wiggle_s += ctx.dt_s;
            self.yaw_tau * (TAU * self.yaw_f * self.wiggle_s).sin()
        } else {
            0.0
        };
        // The lateral push is along the hole's x and y; the feed-forward is in the TCP frame.
        let f = ctx.state.pose.rotation.inverse() * (ctx.hole.rotation * Vector3::new(fx, fy, 0.0));
        still(cmd, Pose::from_parts(p.translation, rot), Wrench::new(f.x, f.y, f.z + push, 0.0, 0.0, tz));
        let mut k = self.k_slide;
        if ctx.depth_m >= self.engaged {
            k[5] = self.engaged_k_yaw;
        }
        self.set_gains(cmd, &k);
        Ok(Status::Running)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tacdiff_core::observation::Observation;
    use tacdiff_core::primitive::PrimitiveFactory;
    use tacdiff_core::robot::RobotState;

    /// Ticks `prim` for `seconds` at 1 kHz from `t0` with the peg at `depth` [m] and the hole
    /// pushing back with `pushback` [N]; returns the phases seen (in order) and the largest
    /// commanded yaw torque.
    fn run(
        prim: &mut dyn Primitive,
        t0: f64,
        seconds: f64,
        depth: f64,
        pushback: f64,
    ) -> Result<(Vec<&'static str>, f64), PluginError> {
        let hole = Pose::identity();
        let state = RobotState {
            pose: Pose::from_parts(Vector3::new(0.0, 0.0, depth).into(), UnitQuaternion::identity()),
            ..RobotState::default()
        };
        let mut obs = Observation([0.0; 18]);
        obs.0[2] = -pushback;
        let mut cmd = Command::hold(Pose::identity());
        let (mut seen, mut tz_max) = (Vec::new(), 0.0f64);
        for k in 0..(seconds * 1000.0).round() as usize {
            let ctx = TickContext {
                time_s: t0 + k as f64 * 1e-3,
                dt_s: 1e-3,
                state: &state,
                observation: &obs,
                hole: &hole,
                depth_m: depth,
            };
            if t0 == 0.0 && k == 0 {
                prim.start(&ctx)?;
            }
            prim.tick(&ctx, &mut cmd)?;
            if seen.last() != Some(&prim.phase()) {
                seen.push(prim.phase());
            }
            if let tacdiff_core::command::FeedForward::Wrench(w) = cmd.feed_forward {
                tz_max = tz_max.max(w[5].abs());
            }
        }
        Ok((seen, tz_max))
    }

    #[test]
    fn the_state_detector_switches_between_wiggle_and_push() -> Result<(), PluginError> {
        let f = factory();
        let mut p = f.create(&Params::defaults(f.params()))?;
        // Default timing: tilt 0.6 s, drop 0.3 s, slide 1.5 s, stand 1.5 s, then insertion.
        let (seen, tz) = run(p.as_mut(), 0.0, 3.9, 0.0, 10.0)?;
        assert_eq!(seen, ["tilt", "drop", "slide", "stand"]);
        assert_eq!(tz, 0.0);
        // Resting on the lip, pushed back: wiggle, an oscillating yaw torque of the amplitude.
        let (seen, tz) = run(p.as_mut(), 3.9, 1.0, 0.0, 10.0)?;
        assert_eq!(seen, ["wiggle"]);
        assert!((tz - 0.05).abs() < 1e-3, "{tz}");
        // In the hole (past engage_depth_m): push, no search torque.
        let (seen, tz) = run(p.as_mut(), 4.9, 0.5, 0.003, 10.0)?;
        assert_eq!(seen, ["push"]);
        assert_eq!(tz, 0.0);
        // Back on the lip: wiggle again.
        let (seen, _) = run(p.as_mut(), 5.4, 0.5, 0.0, 10.0)?;
        assert_eq!(seen, ["wiggle"]);
        Ok(())
    }
    #[test]
    fn align_only_succeeds_after_the_stand_up() -> Result<(), PluginError> {
        let f = factory();
        let mut params = Params::defaults(f.params());
        params.set("align_only", tacdiff_core::params::ParamValue::Bool(true));
        let mut p = f.create(&params)?;
        let (seen, _) = run(p.as_mut(), 0.0, 3.85, 0.0, 10.0)?;
        assert_eq!(seen, ["tilt", "drop", "slide", "stand"]);
        let hole = Pose::identity();
        let state = RobotState::default();
        let obs = Observation([0.0; 18]);
        let ctx = TickContext {
            time_s: 3.95,
            dt_s: 1e-3,
            state: &state,
            observation: &obs,
            hole: &hole,
            depth_m: 0.0,
        };
        let mut cmd = Command::hold(Pose::identity());
        assert_eq!(p.tick(&ctx, &mut cmd)?, Status::Success);
        // The hand-over command pushes along the axis, upright, with the stand-up's gains.
        match cmd.feed_forward {
            tacdiff_core::command::FeedForward::Wrench(w) => assert_eq!(w[2], 10.0),
            _ => panic!("a direct wrench is expected"),
        }
        assert_eq!(cmd.stiffness[(5, 5)], 0.0);
        Ok(())
    }
}
