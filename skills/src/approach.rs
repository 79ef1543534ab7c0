//! `approach`: move to a pose above the hole under impedance (the reference skill's phase p0).

use crate::factory::SkillFactory;
use crate::impedance::{self, Impedance};
use crate::motion::{in_hole, set_impedance, slerp, still, trapezoid};
use tacdiff_core::command::Command;
use tacdiff_core::nalgebra::{Translation3, Vector3};
use tacdiff_core::params::{Param, ParamDefault, ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::primitive::{Primitive, Status, TickContext};
use tacdiff_core::spatial::{Pose, Twist, Wrench};

const HEIGHT: Param<f64> = Param::scalar(
    "height_m",
    "m",
    0.01,
    -0.5,
    1.0,
    "target height of the TCP above the hole entry, along the hole axis",
);
const OFFSET: Param<[f64; 2]> = Param::vector(
    "offset_m",
    "m",
    &[0.0, 0.0],
    -0.5,
    0.5,
    "target offset across the hole axis (x, y in the hole frame)",
);
const SPEED: Param<f64> =
    Param::scalar("speed_m_s", "m/s", 0.1, 1e-4, 1.0, "translational speed limit of the set-point");
const ACCELERATION: Param<f64> = Param::scalar(
    "acceleration_m_s2",
    "m/s^2",
    0.5,
    1e-3,
    10.0,
    "translational acceleration limit of the set-point",
);
const STIFFNESS: Param<[f64; 6]> = impedance::STIFFNESS
    .with_default(ParamDefault::Vector(&[1500.0, 1500.0, 1500.0, 100.0, 100.0, 100.0]))
    .with_doc("Cartesian stiffness K in the target frame");
const TOLERANCE: Param<f64> =
    Param::scalar("tolerance_m", "m", 0.001, 1e-5, 0.1, "success when the TCP is this close to the target");
const SETTLE_SPEED: Param<f64> =
    Param::scalar("settle_speed_m_s", "m/s", 0.01, 1e-5, 1.0, "and slower than this");

const PARAMS: &[ParamSpec] = &[
    HEIGHT.spec(),
    OFFSET.spec(),
    SPEED.spec(),
    ACCELERATION.spec(),
    STIFFNESS.spec(),
    impedance::DAMPING_RATIO.spec(),
    TOLERANCE.spec(),
    SETTLE_SPEED.spec(),
];

/// The approach primitive.
pub struct Approach {
    height: f64,
    offset: [f64; 2],
    speed: f64,
    accel: f64,
    stiffness: [f64; 6],
    zeta: f64,
    tolerance: f64,
    settle: f64,
    start: Pose,
    target: Pose,
    started_s: f64,
}

pub(crate) fn factory() -> SkillFactory {
    SkillFactory::new(
        "approach",
        "move to a pose above the hole under impedance (reference phase p0)",
        PARAMS,
        |p: &Params| {
            let Impedance { stiffness, damping_ratio: zeta } = Impedance::read(p);
            Ok(Box::new(Approach {
                height: p.get(HEIGHT),
                offset: p.get(OFFSET),
                speed: p.get(SPEED),
                accel: p.get(ACCELERATION),
                stiffness,
                zeta,
                tolerance: p.get(TOLERANCE),
                settle: p.get(SETTLE_SPEED),
                start: Pose::identity(),
                target: Pose::identity(),
                started_s: 0.0,
            }))
        },
    )
}

impl Primitive for Approach {
    fn start(&mut self, ctx: &TickContext<'_>) -> Result<(), PluginError> {
        self.start = ctx.state.pose;
        self.target = in_hole(ctx.hole, Vector3::new(self.offset[0], self.offset[1], -self.height));
        self.started_s = ctx.time_s;
        Ok(())
    }

    fn tick(&mut self, ctx: &TickContext<'_>, cmd: &mut Command) -> Result<Status, PluginError> {
        let delta = self.target.translation.vector - self.start.translation.vector;
        let length = delta.norm();
        let t = ctx.time_s - self.started_s;
        let (d, v) = trapezoid(length, self.speed, self.accel, t);
        let dir = if length > 0.0 { delta / length } else { Vector3::zeros() };
        let s = if length > 0.0 { d / length } else { 1.0 };
        let pose = Pose::from_parts(
            Translation3::from(self.start.translation.vector + dir * d),
            slerp(&self.start.rotation, &self.target.rotation, s),
        );
        still(cmd, pose, Wrench::zeros());
        let lin = dir * v;
        cmd.twist = Twist::new(lin.x, lin.y, lin.z, 0.0, 0.0, 0.0);
        set_impedance(cmd, &self.stiffness, self.zeta);
        let err = (self.target.translation.vector - ctx.state.pose.translation.vector).norm();
        let speed = ctx.state.twist.fixed_rows::<3>(0).norm();
        Ok(if s >= 1.0 && err < self.tolerance && speed < self.settle {
            Status::Success
        } else {
            Status::Running
        })
    }
}
