//! `policy_insert`: the insertion primitive whose feed-forward wrench comes from the task's policy
//! through its filter (the paper's Figure 1). x_d is the hole pose at the goal depth.

use crate::factory::SkillFactory;
use crate::impedance::{self, DampingFloor, Impedance};
use crate::motion::{floor_damping, in_hole, set_impedance, still};
use tacdiff_core::command::{Command, FeedForward};
use tacdiff_core::nalgebra::Vector3;
use tacdiff_core::params::{Param, ParamDefault, ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::primitive::{Primitive, Status, TickContext};
use tacdiff_core::spatial::Wrench;

const DEPTH: Param<f64> =
    Param::scalar("depth_m", "m", 0.02, 0.0, 1.0, "success at this depth; also the set-point depth");
const STIFFNESS: Param<[f64; 6]> = impedance::STIFFNESS
    .with_default(ParamDefault::Vector(&[500.0, 500.0, 0.0, 800.0, 800.0, 800.0]))
    .with_doc("Cartesian stiffness K around the hole pose");
const MIN_DAMPING: Param<f64> = impedance::MIN_DAMPING
    .with_doc("translational damping floor where K is (near) zero (a compliant axis still needs damping)");

const PARAMS: &[ParamSpec] = &[
    DEPTH.spec(),
    STIFFNESS.spec(),
    impedance::DAMPING_RATIO.spec(),
    MIN_DAMPING.spec(),
    impedance::MIN_ROT_DAMPING.spec(),
];

/// The policy-insert primitive.
pub struct PolicyInsert {
    depth: f64,
    stiffness: [f64; 6],
    zeta: f64,
    floors: [f64; 2],
}

pub(crate) fn factory() -> SkillFactory {
    SkillFactory::new(
        "policy_insert",
        "insert with the feed-forward wrench from the task's policy, through its filter",
        PARAMS,
        |p: &Params| {
            let Impedance { stiffness, damping_ratio: zeta } = Impedance::read(p);
            let DampingFloor { translational, rotational } = DampingFloor::read(p);
            let floors = [translational, rotational];
            Ok(Box::new(PolicyInsert { depth: p.get(DEPTH), stiffness, zeta, floors }))
        },
    )
    .running_the_policy()
}

impl Primitive for PolicyInsert {
    fn start(&mut self, _ctx: &TickContext<'_>) -> Result<(), PluginError> {
        Ok(())
    }

    fn tick(&mut self, ctx: &TickContext<'_>, cmd: &mut Command) -> Result<Status, PluginError> {
        still(cmd, in_hole(ctx.hole, Vector3::new(0.0, 0.0, self.depth)), Wrench::zeros());
        cmd.feed_forward = FeedForward::Policy;
        set_impedance(cmd, &self.stiffness, self.zeta);
        floor_damping(cmd, self.floors[0], self.floors[1]);
        Ok(if ctx.depth_m >= self.depth { Status::Success } else { Status::Running })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tacdiff_core::observation::Observation;
    use tacdiff_core::params::ParamValue;
    use tacdiff_core::primitive::PrimitiveFactory;
    use tacdiff_core::robot::RobotState;
    use tacdiff_core::spatial::Pose;

    #[test]
    fn damping_floors_hold_where_the_stiffness_is_zero() -> Result<(), PluginError> {
        let f = factory();
        let mut params = Params::defaults(f.params());
        params.set("stiffness", ParamValue::Vector(vec![0.0, 0.0, 0.0, 100.0, 100.0, 1.0]));
        params.set("damping_ratio", ParamValue::Scalar(2.5));
        params.set("min_damping", ParamValue::Scalar(40.0));
        params.set("min_rot_damping", ParamValue::Scalar(0.2));
        let mut p = f.create(&params)?;
        let (hole, state, obs) = (Pose::identity(), RobotState::default(), Observation([0.0; 18]));
        let ctx = TickContext {
            time_s: 0.0,
            dt_s: 1e-3,
            state: &state,
            observation: &obs,
            hole: &hole,
            depth_m: 0.0,
        };
        let mut cmd = Command::hold(Pose::identity());
        p.start(&ctx)?;
        assert_eq!(p.tick(&ctx, &mut cmd)?, Status::Running);
        assert!(matches!(cmd.feed_forward, FeedForward::Policy));
        for i in 0..3 {
            assert_eq!(cmd.damping[(i, i)], 40.0, "axis {i}");
        }
        // 2 zeta sqrt(K) = 50 about x and y is above the floor; 2 zeta sqrt(1) = 5 about z too.
        assert!((cmd.damping[(3, 3)] - 50.0).abs() < 1e-9);
        assert!((cmd.damping[(5, 5)] - 5.0).abs() < 1e-9);
        Ok(())
    }
}
