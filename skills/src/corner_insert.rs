//! `corner_insert`: corner-first tilted insertion of a prismatic peg whose hole is perturbed in
//! position and in yaw about its axis. The peg is lifted, shifted towards the hole's centre and
//! tilted about the axis across one face diagonal, so that one corner of its bottom face is the
//! lowest point and lies over the hole whatever the perturbation; pushed down, the corner drops
//! into the hole, and a lateral push slides it into the hole's corner, which registers x and y.
//! The peg is then stood up about that corner, still pushed into the corner, with a low
//! rotational stiffness about the hole axis: the two walls at the corner turn the peg's yaw into
//! the hole's. Finally it is pushed straight in, compliant laterally and in yaw.

use crate::factory::SkillFactory;
use crate::motion::{in_hole, still};
use std::f64::consts::TAU;
use tacdiff_core::command::Command;
use tacdiff_core::nalgebra::{Unit, UnitQuaternion, Vector3};
use tacdiff_core::params::{ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::primitive::{Primitive, Status, TickContext};
use tacdiff_core::spatial::{Pose, Wrench, damping_for, diagonal6};

const PARAMS: &[ParamSpec] = &[
    ParamSpec::scalar("depth_m", "m", 0.02, 0.0, 1.0, "success at this depth along the nominal hole axis"),
    ParamSpec::vector(
        "corner_m",
        "m",
        &[0.0175, 0.0125],
        0.0,
        0.1,
        "the leading corner of the bottom face (x, y) in the TCP frame (half the profile size)",
    ),
    ParamSpec::scalar(
        "offset_m",
        "m",
        0.0035,
        0.0,
        0.02,
        "shift of the peg towards the hole centre (along -x and -y) before the corner drops",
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
        "after the stand-up: amplitude of an oscillating feed-forward torque about the hole axis (yaw search)",
    ),
    ParamSpec::scalar("yaw_frequency_hz", "Hz", 1.0, 0.0, 20.0, "frequency of the yaw search torque"),
    ParamSpec::scalar(
        "engaged_depth_m",
        "m",
        0.002,
        0.0,
        0.1,
        "deeper than this the peg is in the hole: no yaw search torque (a round peg would spin)",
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
}

pub(crate) fn factory() -> SkillFactory {
    SkillFactory::new(
        "corner_insert",
        "corner-first tilted insertion: drop one corner into the hole, slide it into the hole's corner, stand the peg up yaw-compliant, push in",
        PARAMS,
        |p: &Params| {
            Ok(Box::new(CornerInsert {
                depth: p.scalar("depth_m"),
                corner: p.vector::<2>("corner_m"),
                offset: p.scalar("offset_m"),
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
            }))
        },
    )
}

impl CornerInsert {
    fn set_gains(&self, cmd: &mut Command, k: &[f64; 6]) {
        cmd.stiffness = diagonal6(k);
        cmd.damping = damping_for(&cmd.stiffness, self.zeta);
        for i in 0..6 {
            let floor = if i < 3 { self.d_min } else { self.d_rot_min };
            if cmd.damping[(i, i)] < floor {
                cmd.damping[(i, i)] = floor;
            }
        }
    }
}

impl Primitive for CornerInsert {
    fn start(&mut self, ctx: &TickContext<'_>) -> Result<(), PluginError> {
        self.started_s = ctx.time_s;
        self.upright = ctx.hole.rotation;
        // The corner (a, b) goes down (+z) under a rotation about (b, -a, 0).
        let axis = Unit::new_normalize(Vector3::new(self.corner[1], -self.corner[0], 0.0));
        self.tilted = self.upright * UnitQuaternion::from_axis_angle(&axis, self.tilt);
        Ok(())
    }

    fn tick(&mut self, ctx: &TickContext<'_>, cmd: &mut Command) -> Result<Status, PluginError> {
        let t = ctx.time_s - self.started_s;
        let xy = ctx.hole.inverse() * ctx.state.pose;
        let (x, y) = (xy.translation.x, xy.translation.y);
        if ctx.depth_m >= self.depth {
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
            let p = in_hole(ctx.hole, Vector3::new(-self.offset, -self.offset, -self.lift));
            still(cmd, Pose::from_parts(p.translation, self.tilted), Wrench::zeros());
            self.set_gains(cmd, &self.k_tilt);
            return Ok(Status::Running);
        }
        let t = t - self.t_tilt;
        let p = in_hole(ctx.hole, Vector3::new(x, y, self.depth));
        let t_up = self.t_drop + self.t_slide;
        let (rot, fc, push) = if t < self.t_drop {
            (self.tilted, 0.0, self.slide_push)
        } else if t < t_up {
            (self.tilted, self.fc, self.slide_push)
        } else if t < t_up + self.t_stand {
            (self.tilted.slerp(&self.upright, (t - t_up) / self.t_stand), self.fc, self.push)
        } else {
            (self.upright, self.fc_in, self.push)
        };
        // Push towards +x, +y up to `travel`, back beyond it (smoothly over 0.5 mm).
        let fx = fc * ((self.travel - x) / 5e-4).clamp(-1.0, 1.0);
        let fy = fc * ((self.travel - y) / 5e-4).clamp(-1.0, 1.0);
        let tz = if t >= t_up + self.t_stand && ctx.depth_m < self.engaged {
            self.yaw_tau * (TAU * self.yaw_f * (t - t_up - self.t_stand)).sin()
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
