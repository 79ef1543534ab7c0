//! `contact`: move along the hole axis until the external force says the peg touches, then hold
//! (the reference skill's phase p1).

use crate::factory::SkillFactory;
use crate::impedance::{self, Impedance};
use crate::motion::{hole_axis, set_impedance, still};
use tacdiff_core::command::Command;
use tacdiff_core::nalgebra::Translation3;
use tacdiff_core::params::{Param, ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::primitive::{Primitive, Status, TickContext};
use tacdiff_core::spatial::{Pose, Twist, Wrench};

const SPEED: Param<f64> =
    Param::scalar("speed_m_s", "m/s", 0.03, 1e-4, 0.5, "set-point speed along the hole axis");
const FORCE_THRESHOLD: Param<f64> = Param::scalar(
    "force_threshold_n",
    "N",
    3.0,
    0.1,
    100.0,
    "contact when the external force along the axis exceeds this",
);
const MAX_TRAVEL: Param<f64> =
    Param::scalar("max_travel_m", "m", 0.05, 1e-4, 1.0, "fail when no contact within this travel");

const CENTRE: Param<bool> = Param::flag(
    "centre",
    false,
    "move down the nominal hole axis itself (true) or along it from where the TCP is (false)",
);

const PARAMS: &[ParamSpec] = &[
    SPEED.spec(),
    FORCE_THRESHOLD.spec(),
    MAX_TRAVEL.spec(),
    impedance::STIFFNESS.spec(),
    impedance::DAMPING_RATIO.spec(),
    CENTRE.spec(),
];

/// The contact primitive.
pub struct Contact {
    speed: f64,
    threshold: f64,
    max_travel: f64,
    stiffness: [f64; 6],
    zeta: f64,
    centre: bool,
    start: Pose,
    started_s: f64,
}

pub(crate) fn factory() -> SkillFactory {
    SkillFactory::new(
        "contact",
        "move along the hole axis until the external force exceeds a threshold (reference phase p1)",
        PARAMS,
        |p: &Params| {
            let Impedance { stiffness, damping_ratio: zeta } = Impedance::read(p);
            Ok(Box::new(Contact {
                speed: p.get(SPEED),
                threshold: p.get(FORCE_THRESHOLD),
                max_travel: p.get(MAX_TRAVEL),
                stiffness,
                zeta,
                centre: p.get(CENTRE),
                start: Pose::identity(),
                started_s: 0.0,
            }))
        },
    )
}

impl Primitive for Contact {
    fn start(&mut self, ctx: &TickContext<'_>) -> Result<(), PluginError> {
        let mut p = ctx.state.pose.translation;
        if self.centre {
            // The point of the hole axis at the TCP's current depth.
            let axis = hole_axis(ctx.hole);
            let h = ctx.hole.translation.vector;
            p.vector = h + axis * axis.dot(&(p.vector - h));
        }
        self.start = Pose::from_parts(p, ctx.hole.rotation);
        self.started_s = ctx.time_s;
        Ok(())
    }

    fn tick(&mut self, ctx: &TickContext<'_>, cmd: &mut Command) -> Result<Status, PluginError> {
        let axis = hole_axis(ctx.hole);
        // F_ext in the TCP frame; the TCP's z is the hole axis when aligned. The table pushes back.
        let pushback = -ctx.observation.0[2];
        if pushback > self.threshold {
            still(cmd, ctx.state.pose, Wrench::zeros());
            set_impedance(cmd, &self.stiffness, self.zeta);
            return Ok(Status::Success);
        }
        let travel = self.speed * (ctx.time_s - self.started_s);
        if travel > self.max_travel {
            return Ok(Status::Failure);
        }
        let pose = Pose::from_parts(
            Translation3::from(self.start.translation.vector + axis * travel),
            self.start.rotation,
        );
        still(cmd, pose, Wrench::zeros());
        let v = axis * self.speed;
        cmd.twist = Twist::new(v.x, v.y, v.z, 0.0, 0.0, 0.0);
        set_impedance(cmd, &self.stiffness, self.zeta);
        Ok(Status::Running)
    }
}
