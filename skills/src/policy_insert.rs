//! `policy_insert`: the insertion primitive whose feed-forward wrench comes from the task's policy
//! through its filter (the paper's Figure 1). x_d is the hole pose at the goal depth.

use crate::factory::SkillFactory;
use crate::motion::{impedance, in_hole, set_impedance, still};
use tacdiff_core::command::{Command, FeedForward};
use tacdiff_core::nalgebra::Vector3;
use tacdiff_core::params::{ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::primitive::{Primitive, Status, TickContext};
use tacdiff_core::spatial::Wrench;

const PARAMS: &[ParamSpec] = &[
    ParamSpec::scalar("depth_m", "m", 0.02, 0.0, 1.0, "success at this depth; also the set-point depth"),
    ParamSpec::vector(
        "stiffness",
        "N/m, Nm/rad",
        &[500.0, 500.0, 0.0, 800.0, 800.0, 800.0],
        0.0,
        1e5,
        "Cartesian stiffness K around the hole pose",
    ),
    ParamSpec::scalar("damping_ratio", "1", 1.0, 0.0, 5.0, "damping D = 2 zeta sqrt(K)"),
];

/// The policy-insert primitive.
pub struct PolicyInsert {
    depth: f64,
    stiffness: [f64; 6],
    zeta: f64,
}

pub(crate) fn factory() -> SkillFactory {
    SkillFactory::new(
        "policy_insert",
        "insert with the feed-forward wrench from the task's policy, through its filter",
        PARAMS,
        |p: &Params| {
            let (stiffness, zeta) = impedance(p);
            Ok(Box::new(PolicyInsert { depth: p.scalar("depth_m"), stiffness, zeta }))
        },
    )
}

impl Primitive for PolicyInsert {
    fn start(&mut self, _ctx: &TickContext<'_>) -> Result<(), PluginError> {
        Ok(())
    }

    fn tick(&mut self, ctx: &TickContext<'_>, cmd: &mut Command) -> Result<Status, PluginError> {
        still(cmd, in_hole(ctx.hole, Vector3::new(0.0, 0.0, self.depth)), Wrench::zeros());
        cmd.feed_forward = FeedForward::Policy;
        set_impedance(cmd, &self.stiffness, self.zeta);
        Ok(if ctx.depth_m >= self.depth { Status::Success } else { Status::Running })
    }
}
