//! The primitive plugin kind: the leaves of a tree that move the robot (approach, contact,
//! wiggle, push-insert, policy-insert, scripted primitives).

mod script;

pub use script::{ScriptPrimitive, ScriptPrimitiveSpec};

use crate::command::Command;
use crate::error::PluginError;
use crate::observation::Observation;
use crate::params::{ParamSpec, Params};
use crate::robot::RobotState;
use crate::spatial::Pose;

/// Result of one tick of a tree node.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Not done yet; tick again next cycle.
    Running,
    /// Done, goal reached.
    Success,
    /// Done, goal not reached.
    Failure,
}

/// Everything a primitive may read during a tick.
#[derive(Clone, Copy, Debug)]
pub struct TickContext<'a> {
    /// Trial time [s].
    pub time_s: f64,
    /// Control period [s].
    pub dt_s: f64,
    /// Measured robot state.
    pub state: &'a RobotState,
    /// The observation built from it.
    pub observation: &'a Observation,
    /// The task's nominal hole frame: origin at the centre of the hole's entry, z pointing into
    /// the hole. This is what the robot believes; a simulator may have perturbed the true hole.
    pub hole: &'a Pose,
    /// Insertion depth of the TCP along the nominal hole's z axis [m] (positive inside).
    pub depth_m: f64,
}

/// A running primitive. One instance per tree leaf; the tree calls `start` when the leaf becomes
/// active, `tick` every cycle it is ticked, and `halt` when a parent stops ticking it.
pub trait Primitive: Send {
    /// The leaf became active. The primitive typically latches its start pose here.
    fn start(&mut self, ctx: &TickContext<'_>) -> Result<(), PluginError>;
    /// One cycle: write the command and say whether the goal is reached. `command` holds the
    /// previous tick's command on entry. Must not allocate (script primitives excepted).
    fn tick(&mut self, ctx: &TickContext<'_>, command: &mut Command) -> Result<Status, PluginError>;
    /// The leaf was abandoned by its parent while running. The executor holds a safe command
    /// afterwards unless another primitive takes over in the same cycle.
    fn halt(&mut self) {}
    /// The sub-phase the primitive is in after its latest tick (`"wiggle"`, `"push"`), for
    /// recordings and plots; `""` when it has none. A `&'static str` so that reading it every
    /// tick allocates nothing.
    fn phase(&self) -> &'static str {
        ""
    }
}

/// Builds primitives of one kind from their parameters.
pub trait PrimitiveFactory: Send + Sync {
    /// Name used in tree files (`action: {primitive: NAME}`).
    fn name(&self) -> &str;
    /// One-line description.
    fn description(&self) -> &str;
    /// Accepted parameters, with units and ranges.
    fn params(&self) -> &[ParamSpec];
    /// Builds one instance.
    fn create(&self, params: &Params) -> Result<Box<dyn Primitive>, PluginError>;
    /// Whether its command can ask for the task's policy ([`crate::command::FeedForward::Policy`]):
    /// a task whose tree has no such action never runs its policy or its filter, which the task
    /// loader warns about.
    fn runs_policy(&self) -> bool {
        false
    }
}
