//! `push_insert`: push along the hole axis with a compliant stiffness until the depth is reached
//! (the reference skill's phase p3).

use crate::factory::SkillFactory;
use crate::impedance::{self, Impedance};
use crate::motion::{set_impedance, still};
use tacdiff_core::command::Command;
use tacdiff_core::params::{Param, ParamDefault, ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::primitive::{Primitive, Status, TickContext};
use tacdiff_core::spatial::{Pose, Wrench};

const FORCE: Param<f64> =
    Param::scalar("force_n", "N", 10.0, 0.0, 100.0, "feed-forward push along the TCP z axis");
const DEPTH: Param<f64> =
    Param::scalar("depth_m", "m", 0.02, 0.0, 1.0, "success at this depth along the nominal hole axis");
const STIFFNESS: Param<[f64; 6]> = impedance::STIFFNESS
    .with_default(ParamDefault::Vector(&[500.0, 500.0, 0.0, 800.0, 800.0, 800.0]))
    .with_doc("Cartesian stiffness K (zero along the axis: the push alone drives it)");

const PARAMS: &[ParamSpec] = &[FORCE.spec(), DEPTH.spec(), STIFFNESS.spec(), impedance::DAMPING_RATIO.spec()];

/// The push-insert primitive.
pub struct PushInsert {
    force: f64,
    depth: f64,
    stiffness: [f64; 6],
    zeta: f64,
    anchor: Pose,
}

pub(crate) fn factory() -> SkillFactory {
    SkillFactory::new(
        "push_insert",
        "push along the hole axis until the depth is reached (reference phase p3)",
        PARAMS,
        |p: &Params| {
            let Impedance { stiffness, damping_ratio: zeta } = Impedance::read(p);
            Ok(Box::new(PushInsert {
                force: p.get(FORCE),
                depth: p.get(DEPTH),
                stiffness,
                zeta,
                anchor: Pose::identity(),
            }))
        },
    )
}

impl Primitive for PushInsert {
    fn start(&mut self, ctx: &TickContext<'_>) -> Result<(), PluginError> {
        // Lateral set-point: where the peg is now, aligned with the hole.
        self.anchor = Pose::from_parts(ctx.state.pose.translation, ctx.hole.rotation);
        Ok(())
    }

    fn tick(&mut self, ctx: &TickContext<'_>, cmd: &mut Command) -> Result<Status, PluginError> {
        still(cmd, self.anchor, Wrench::new(0.0, 0.0, self.force, 0.0, 0.0, 0.0));
        set_impedance(cmd, &self.stiffness, self.zeta);
        Ok(if ctx.depth_m >= self.depth { Status::Success } else { Status::Running })
    }
}
