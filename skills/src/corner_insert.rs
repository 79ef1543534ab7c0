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
use crate::motion::{floor_damping, in_hole, set_impedance, still};
use crate::state::{DetectorConfig, InsertState, StateDetector};
use std::f64::consts::TAU;
use tacdiff_core::command::Command;
use tacdiff_core::nalgebra::{Unit, UnitQuaternion, Vector3};
use tacdiff_core::params::{ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::primitive::{Primitive, Status, TickContext};
use tacdiff_core::spatial::{Pose, Wrench};

const PARAMS: &[ParamSpec] = &[
    ParamSpec::scalar("depth_m", "m", 0.02, 0.0, 1.0, "success at this depth along the nominal hole axis"),
    ParamSpec::flag(
        "align_only",
        false,
        "succeed at the end of the stand-up (tilt, drop, slide, stand only), leaving the insertion to the next leaf (a policy)",
    ),
    ParamSpec::vector(
        "corner_m",
        "m",
        &[0.0175, 0.0125],
        0.0,
        0.1,
        "the direction (x, y in the TCP frame) the peg tilts down along, towards the leading corner of its bottom face; only the direction counts. For a box profile use its half-sizes swapped, [size_y / 2, size_x / 2]: tilting towards the long faces (measured in doc/expert.md)",
    ),
    ParamSpec::scalar(
        "offset_m",
        "m",
        0.0035,
        0.0,
        0.02,
        "shift of the peg towards the hole centre (along -x and -y) before the corner drops",
    ),
    ParamSpec::vector(
        "shift_m",
        "m",
        &[0.0, 0.0],
        0.0,
        0.02,
        "further shift along -x and -y, per axis, on top of offset_m (a thin profile such as the key's needs different ones)",
    ),
    ParamSpec::scalar("tilt_rad", "rad", 0.16, 0.0, 0.5, "tilt about the axis across the face diagonal"),
    ParamSpec::scalar("lift_m", "m", 0.003, 0.0, 0.05, "lift above the entry while tilting and shifting"),
    ParamSpec::scalar("tilt_time_s", "s", 0.6, 0.01, 10.0, "duration of the lift, shift and tilt"),
    ParamSpec::scalar(
        "drop_time_s",
        "s",
        0.3,
        0.0,
        10.0,
        "duration of the drop (push only, tilted) before the slide",
    ),
    ParamSpec::scalar("slide_time_s", "s", 1.5, 0.01, 10.0, "duration of the slide into the corner"),
    ParamSpec::scalar(
        "travel_m",
        "m",
        0.0035,
        0.0,
        0.05,
        "the lateral push into the corner turns into a pull beyond this offset from the nominal axis (x and y)",
    ),
    ParamSpec::scalar(
        "yaw_torque_nm",
        "Nm",
        0.05,
        0.0,
        10.0,
        "wiggle (after the stand-up, stuck on the lip): amplitude of an oscillating feed-forward torque about the hole axis (yaw search)",
    ),
    ParamSpec::scalar("yaw_frequency_hz", "Hz", 1.0, 0.0, 20.0, "wiggle: frequency of the yaw search torque"),
    ParamSpec::scalar(
        "engaged_depth_m",
        "m",
        0.002,
        0.0,
        0.1,
        "state detection: deeper than this the peg is in the hole (push, no yaw search: a round peg would spin)",
    ),
    ParamSpec::scalar(
        "engage_speed_m_s",
        "m/s",
        0.004,
        0.0,
        1.0,
        "state detection: moving into the hole faster than this counts as sliding in (push)",
    ),
    ParamSpec::scalar(
        "contact_force_n",
        "N",
        3.0,
        0.0,
        100.0,
        "state detection: axial contact force above which a peg that is not sliding in is stuck (wiggle)",
    ),
    ParamSpec::scalar("stand_time_s", "s", 1.5, 0.01, 10.0, "duration of the stand-up about the corner"),
    ParamSpec::scalar("push_n", "N", 10.0, 0.0, 100.0, "push along the TCP z axis from the stand-up on"),
    ParamSpec::scalar(
        "slide_push_n",
        "N",
        5.0,
        0.0,
        100.0,
        "push along the TCP z axis while dropping and sliding (low: friction on the lip stays below the lateral push)",
    ),
    ParamSpec::scalar(
        "corner_force_n",
        "N",
        5.0,
        0.0,
        100.0,
        "lateral feed-forward force along each of +x and +y (into the hole's corner) while sliding and standing up",
    ),
    ParamSpec::scalar(
        "insert_corner_force_n",
        "N",
        1.0,
        0.0,
        100.0,
        "lateral feed-forward force along each of +x and +y while pushing in",
    ),
    ParamSpec::vector(
        "tilt_stiffness",
        "N/m, Nm/rad",
        &[1000.0, 1000.0, 2000.0, 100.0, 100.0, 100.0],
        0.0,
        1e5,
        "stiffness K while lifting, shifting and tilting",
    ),
    ParamSpec::vector(
        "slide_stiffness",
        "N/m, Nm/rad",
        &[0.0, 0.0, 0.0, 100.0, 100.0, 0.0],
        0.0,
        1e5,
        "stiffness K while sliding, standing up and pushing in (low about z: yaw compliance)",
    ),
    ParamSpec::scalar(
        "engaged_yaw_stiffness",
        "Nm/rad",
        1.0,
        0.0,
        1e4,
        "rotational stiffness about the hole axis once deeper than engaged_depth_m (holds a round peg's yaw)",
    ),
    ParamSpec::scalar("damping_ratio", "1", 2.5, 0.0, 10.0, "damping D = 2 zeta sqrt(K) (per unit mass)"),
    ParamSpec::scalar(
        "min_damping",
        "N s/m",
        40.0,
        0.0,
        1e4,
        "translational damping floor where K is (near) zero",
    ),
    ParamSpec::scalar(
        "min_rot_damping",
        "Nm s/rad",
        0.2,
        0.0,
        1e3,
        "rotational damping floor where K is (near) zero",
    ),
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
    d_min: f64,
    d_rot_min: f64,
    started_s: f64,
    tilted: UnitQuaternion<f64>,
    upright: UnitQuaternion<f64>,
    detector: StateDetector,
    /// Time spent wiggling [s]: the search torque's clock, so that it resumes where it stopped.
    wiggle_s: f64,
    phase: &'static str,
}

pub(crate) fn factory() -> SkillFactory {
    SkillFactory::new(
        "corner_insert",
        "corner-first tilted insertion: drop one corner into the hole, slide it into the hole's corner, stand the peg up yaw-compliant, push in",
        PARAMS,
        |p: &Params| {
            Ok(Box::new(CornerInsert {
                depth: p.scalar("depth_m"),
                align_only: p.flag("align_only"),
                corner: p.vector::<2>("corner_m"),
                offset: p.scalar("offset_m"),
                shift: p.vector::<2>("shift_m"),
                tilt: p.scalar("tilt_rad"),
                lift: p.scalar("lift_m"),
                t_tilt: p.scalar("tilt_time_s"),
                t_drop: p.scalar("drop_time_s"),
                t_slide: p.scalar("slide_time_s"),
                travel: p.scalar("travel_m"),
                yaw_tau: p.scalar("yaw_torque_nm"),
                yaw_f: p.scalar("yaw_frequency_hz"),
                engaged: p.scalar("engaged_depth_m"),
                engaged_k_yaw: p.scalar("engaged_yaw_stiffness"),
                t_stand: p.scalar("stand_time_s"),
                push: p.scalar("push_n"),
                slide_push: p.scalar("slide_push_n"),
                fc: p.scalar("corner_force_n"),
                fc_in: p.scalar("insert_corner_force_n"),
                k_tilt: p.vector::<6>("tilt_stiffness"),
                k_slide: p.vector::<6>("slide_stiffness"),
                zeta: p.scalar("damping_ratio"),
                d_min: p.scalar("min_damping"),
                d_rot_min: p.scalar("min_rot_damping"),
                started_s: 0.0,
                tilted: UnitQuaternion::identity(),
                upright: UnitQuaternion::identity(),
                detector: StateDetector::new(DetectorConfig {
                    engage_depth_m: p.scalar("engaged_depth_m"),
                    engage_speed_m_s: p.scalar("engage_speed_m_s"),
                    contact_force_n: p.scalar("contact_force_n"),
                    ..DetectorConfig::default()
                }),
                wiggle_s: 0.0,
                phase: "tilt",
            }))
        },
    )
}

impl CornerInsert {
    fn set_gains(&self, cmd: &mut Command, k: &[f64; 6]) {
        set_impedance(cmd, k, self.zeta);
        floor_damping(cmd, self.d_min, self.d_rot_min);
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
        // In the hole (past engaged_depth_m): push, no search torque.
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
