//! A second tree that labels a trial another tree drives (DAgger's expert).
//!
//! Imitation fails where the learned policy drifts into states its demonstrations never reach.
//! To label those states, the policy's tree drives the robot and the expert's tree is ticked
//! beside it on the same states: its command never reaches the robot, but the wrench the control
//! law would make of it becomes the equivalent action of the tick (a_eq, see
//! [`super::Executor::set_equivalent_reference`]), so a dataset records what the expert would
//! have sent from where the policy went.

use super::{Component, ComponentError};
use crate::command::{Command, FeedForward};
use crate::control_law::{LawInputs, cartesian_wrench};
use crate::delay::cap_damping;
use crate::primitive::TickContext;
use crate::robot::RobotModel;
use crate::spatial::{Pose, Wrench};
use crate::tree::TreeRuntime;

/// The labelling tree and the command it last wrote.
pub(super) struct LabelTree {
    tree: TreeRuntime,
    command: Command,
}

/// What the control law needs beside the command, from the driving loop.
pub(super) struct LawSetting<'a> {
    pub model: &'a RobotModel,
    pub period_s: f64,
    pub delay_ticks: u32,
    pub add_gravity: bool,
}

impl LabelTree {
    pub(super) fn new(tree: TreeRuntime) -> Self {
        Self { tree, command: Command::hold(Pose::identity()) }
    }

    /// A new trial: the tree back at its start. Allocates (the tree's reset does): outside the control loop.
    pub(super) fn reset(&mut self) {
        self.tree.reset();
    }

    /// The first tick's pose: what the label holds until the tree writes a command.
    pub(super) fn start_at(&mut self, pose: Pose) {
        self.command = Command::hold(pose);
    }

    /// Ticks the tree on this tick's state and returns the wrench its command makes (base
    /// frame, feed-forward included), as the executor's control law computes it. A tick in
    /// which the tree writes nothing (it has finished) keeps its last command: the expert
    /// would still be holding it.
    pub(super) fn wrench(
        &mut self,
        ctx: &TickContext<'_>,
        law: &LawSetting<'_>,
    ) -> Result<Wrench, ComponentError> {
        let mut next = self.command;
        let tick = self
            .tree
            .tick(ctx, &mut next)
            .map_err(|e| ComponentError::caused(Component::LabelTree, Some("label tree"), e))?;
        if tick.wrote_command {
            self.command = next;
        }
        let feed_forward = match self.command.feed_forward {
            FeedForward::Wrench(w) => w,
            FeedForward::Policy => {
                return Err(ComponentError::message(
                    Component::LabelTree,
                    "the label tree asks for the policy's feed-forward; it must be an expert's tree, \
                     whose primitives command their own",
                ));
            }
        };
        let mut command = self.command;
        cap_damping(
            &mut command.damping,
            command.pose.rotation.to_rotation_matrix().matrix(),
            law.model,
            law.period_s,
            law.delay_ticks,
        );
        Ok(cartesian_wrench(&LawInputs {
            state: ctx.state,
            model: law.model,
            command: &command,
            feed_forward: &feed_forward,
            add_gravity: law.add_gravity,
        }))
    }
}
