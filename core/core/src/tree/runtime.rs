//! Running a [`TreeDef`] on bonsai-bt, with the halting and timeouts bonsai lacks.
//!
//! Every composite or decorator of the tree becomes its own bonsai `BT` (a *segment*) whose
//! children are all actions: leaves, or references to child segments. This buys three things:
//!
//! - **Halting.** Each leaf remembers the cycle it was last ticked. A leaf that was running and
//!   was not ticked in a cycle has been abandoned by its parent: it gets its `halt` at the end of
//!   that cycle. bonsai has no halting of its own.
//! - **Timeouts and waits that work everywhere.** bonsai rebuilds the children of a memoryless
//!   (reactive) composite every tick, so its own `Timeout` and `Wait` restart forever there
//!   (measured). Here their clocks live in the leaf state, which survives the rebuild.
//! - **Steady ticks that do not allocate.** bonsai rebuilds a child's state by cloning its
//!   behaviour; a clone of `Action(u32)` allocates nothing. Only activating a segment (a reset)
//!   clones a small vector.

use super::load::{NodeKind, TreeDef};
use super::node_error::{FailedLeaf, NodeError};
use super::spec::ParallelPolicy;
use super::status_log::{StatusChange, StatusLog};
use crate::command::Command;
use crate::diag::Diagnostics;
use crate::error::{Cause, Chain};
use crate::plugin::{PluginKind, Registry, contain, create_checked};
use crate::primitive::{Primitive, ScriptPrimitive, ScriptPrimitiveSpec, Status, TickContext};
use crate::script::{Condition, ScriptEngine};
use bonsai_bt::{ActionArgs, BT, Behavior, Event, UpdateArgs};
use std::sync::Arc;

#[derive(Clone, Copy, Debug)]
enum LeafKind {
    Primitive(usize),
    Condition(usize),
    Segment(usize),
    Timeout(usize, f64),
    Retry(usize, u32),
    Wait(f64),
}

#[derive(Clone, Debug)]
struct Leaf {
    kind: LeafKind,
    node: usize,
    active: bool,
    last_cycle: u64,
    started_s: f64,
    tries: u32,
}

/// What one tree tick did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TreeTick {
    /// The root's status.
    pub status: Status,
    /// Whether a primitive wrote the command this cycle (if not, the executor holds).
    pub wrote_command: bool,
}

/// A tree ready to tick.
pub struct TreeRuntime {
    def: TreeDef,
    segments: Vec<Option<BT<u32, ()>>>,
    segment_leaves: Vec<Vec<u32>>,
    leaves: Vec<Leaf>,
    primitives: Vec<Box<dyn Primitive>>,
    conditions: Vec<Condition>,
    cycle: u64,
    finished: Option<Status>,
    writer: Option<u32>,
    error: Option<NodeError>,
    statuses: StatusLog,
}

fn to_bonsai(s: Status) -> bonsai_bt::Status {
    match s {
        Status::Running => bonsai_bt::Status::Running,
        Status::Success => bonsai_bt::Status::Success,
        Status::Failure => bonsai_bt::Status::Failure,
    }
}

fn from_bonsai(s: bonsai_bt::Status) -> Status {
    match s {
        bonsai_bt::Status::Running => Status::Running,
        bonsai_bt::Status::Success => Status::Success,
        bonsai_bt::Status::Failure => Status::Failure,
    }
}

struct Builder<'a> {
    def: &'a TreeDef,
    registry: &'a Registry,
    engine: &'a ScriptEngine,
    rt_segments: Vec<Option<BT<u32, ()>>>,
    segment_leaves: Vec<Vec<u32>>,
    leaves: Vec<Leaf>,
    primitives: Vec<Box<dyn Primitive>>,
    conditions: Vec<Condition>,
    diags: Diagnostics,
}

impl Builder<'_> {
    fn segment(&mut self, node: usize) -> usize {
        let seg = self.rt_segments.len();
        self.rt_segments.push(None);
        self.segment_leaves.push(Vec::new());
        let n = &self.def.nodes[node];
        let children = n.children.clone();
        let kids = |b: &mut Self| children.iter().map(|&c| b.child(c, seg)).collect::<Vec<_>>();
        let behavior = match &n.kind {
            NodeKind::Sequence => Behavior::Sequence(kids(self)),
            NodeKind::Fallback => Behavior::Select(kids(self)),
            NodeKind::ReactiveSequence => Behavior::Sequence(kids(self)).memory(false),
            NodeKind::ReactiveFallback => Behavior::Select(kids(self)).memory(false),
            NodeKind::Parallel(ParallelPolicy::All) => Behavior::WhenAll(kids(self)),
            NodeKind::Parallel(ParallelPolicy::Any) => Behavior::WhenAny(kids(self)),
            NodeKind::Invert => Behavior::Invert(Box::new(self.child(children[0], seg))),
            NodeKind::AlwaysSucceed => Behavior::AlwaysSucceed(Box::new(self.child(children[0], seg))),
            _ => Behavior::Sequence(vec![self.child(node, seg)]),
        };
        self.rt_segments[seg] = Some(BT::new(behavior, ()));
        seg
    }

    fn nested(&mut self, child_seg: usize, seg: usize) {
        let inner = self.segment_leaves[child_seg].clone();
        self.segment_leaves[seg].extend(inner);
    }

    fn child(&mut self, node: usize, seg: usize) -> Behavior<u32> {
        let n = &self.def.nodes[node];
        let kind = match &n.kind {
            NodeKind::Sequence
            | NodeKind::Fallback
            | NodeKind::ReactiveSequence
            | NodeKind::ReactiveFallback
            | NodeKind::Parallel(_)
            | NodeKind::Invert
            | NodeKind::AlwaysSucceed => {
                let s = self.segment(node);
                self.nested(s, seg);
                LeafKind::Segment(s)
            }
            NodeKind::Timeout(secs) => {
                let s = self.segment(n.children[0]);
                self.nested(s, seg);
                LeafKind::Timeout(s, *secs)
            }
            NodeKind::Retry(tries) => {
                let s = self.segment(n.children[0]);
                self.nested(s, seg);
                LeafKind::Retry(s, *tries)
            }
            NodeKind::Wait(secs) => LeafKind::Wait(*secs),
            NodeKind::Condition { source, origin } => {
                match Condition::compile(self.engine, source, origin.clone()) {
                    Ok(c) => {
                        self.conditions.push(c);
                        LeafKind::Condition(self.conditions.len() - 1)
                    }
                    Err(e) => {
                        self.diags.push(e.into());
                        LeafKind::Wait(0.0)
                    }
                }
            }
            NodeKind::Action { primitive, params } => {
                let made = self
                    .registry
                    .primitive(primitive)
                    .ok_or_else(|| format!("unknown primitive `{primitive}`"))
                    .and_then(|f| {
                        create_checked(params, || f.create(params))
                            .map_err(|e| format!("primitive `{primitive}`: {e}"))
                    });
                match made {
                    Ok(p) => {
                        self.primitives.push(p);
                        LeafKind::Primitive(self.primitives.len() - 1)
                    }
                    Err(msg) => {
                        self.diags.push(n.source.error(&n.path, msg));
                        LeafKind::Wait(0.0)
                    }
                }
            }
            NodeKind::Script { file, params } => {
                match ScriptPrimitive::load(self.engine, ScriptPrimitiveSpec { file, params: params.clone() })
                {
                    Ok(p) => {
                        self.primitives.push(Box::new(p));
                        LeafKind::Primitive(self.primitives.len() - 1)
                    }
                    Err(e) => {
                        self.diags.push(e.into());
                        LeafKind::Wait(0.0)
                    }
                }
            }
        };
        let id = self.leaves.len() as u32;
        self.leaves.push(Leaf { kind, node, active: false, last_cycle: 0, started_s: 0.0, tries: 0 });
        self.segment_leaves[seg].push(id);
        Behavior::Action(id)
    }
}

impl TreeRuntime {
    /// Instantiates every primitive and condition of `def`.
    pub fn build(def: TreeDef, registry: &Registry, engine: &ScriptEngine) -> Result<Self, Diagnostics> {
        let mut b = Builder {
            def: &def,
            registry,
            engine,
            rt_segments: Vec::new(),
            segment_leaves: Vec::new(),
            leaves: Vec::new(),
            primitives: Vec::new(),
            conditions: Vec::new(),
            diags: Diagnostics::default(),
        };
        let root = b.segment(def.root);
        debug_assert_eq!(root, 0);
        let Builder { rt_segments, segment_leaves, leaves, primitives, conditions, diags, .. } = b;
        diags.into_result()?;
        let _ = PluginKind::Primitive;
        let statuses = StatusLog::new(def.nodes.len());
        Ok(Self {
            def,
            segments: rt_segments,
            segment_leaves,
            leaves,
            primitives,
            conditions,
            cycle: 0,
            finished: None,
            writer: None,
            error: None,
            statuses,
        })
    }

    /// The definition it runs.
    pub fn def(&self) -> &TreeDef {
        &self.def
    }

    /// Back to the start (a new trial). Allocates (bonsai rebuilds its states): call outside the
    /// control loop.
    pub fn reset(&mut self) {
        for seg in self.segments.iter_mut().flatten() {
            seg.reset_bt();
        }
        for l in &mut self.leaves {
            if l.active
                && let LeafKind::Primitive(i) = l.kind
            {
                self.primitives[i].halt();
            }
            l.active = false;
            l.last_cycle = 0;
        }
        self.cycle = 0;
        self.finished = None;
        self.writer = None;
        self.error = None;
        self.statuses.reset();
    }

    /// Label of the primitive that wrote the command in the last cycle.
    pub fn active_label(&self) -> Option<&str> {
        self.writer.map(|id| self.def.nodes[self.leaves[id as usize].node].label.as_str())
    }

    /// Index of the leaf that wrote the command in the last cycle (stable per tree, for
    /// recordings).
    pub fn active_leaf(&self) -> Option<u32> {
        self.writer
    }

    /// Sub-phase of the primitive that wrote the command in the last cycle (`""` when it has
    /// none, or when no primitive wrote). Allocation-free.
    pub fn active_phase(&self) -> &'static str {
        match self.writer.map(|id| self.leaves[id as usize].kind) {
            Some(LeafKind::Primitive(i)) => self.primitives[i].phase(),
            _ => "",
        }
    }

    /// The node of leaf `id` (as [`TreeRuntime::active_leaf`] numbers them).
    pub fn leaf_node(&self, id: u32) -> Option<&super::load::NodeDef> {
        self.leaves.get(id as usize).map(|l| &self.def.nodes[l.node])
    }

    /// Labels of all leaves, by leaf index.
    pub fn leaf_labels(&self) -> Vec<String> {
        self.leaves.iter().map(|l| self.def.nodes[l.node].label.clone()).collect()
    }

    /// The nodes whose status the last cycle changed (allocation-free; see [`StatusChange`]).
    pub fn status_changes(&self) -> &[StatusChange] {
        self.statuses.changes()
    }

    /// Status changes that did not fit the fixed log since the trial began.
    pub fn status_changes_dropped(&self) -> u64 {
        self.statuses.dropped()
    }

    /// Whether the root has finished, and how.
    pub fn finished(&self) -> Option<Status> {
        self.finished
    }

    /// One cycle. On a primitive or script error the tree stops with that error (located at
    /// the node that failed).
    pub fn tick(&mut self, ctx: &TickContext<'_>, command: &mut Command) -> Result<TreeTick, NodeError> {
        self.statuses.begin_cycle();
        if let Some(status) = self.finished {
            return Ok(TreeTick { status, wrote_command: false });
        }
        self.cycle += 1;
        self.writer = None;
        let status = self.tick_segment(0, ctx, command);
        self.halt_untouched();
        self.statuses.note(self.def.root, Some(status));
        if let Some(e) = self.error.take() {
            self.finished = Some(Status::Failure);
            self.halt_all();
            return Err(e);
        }
        if status != Status::Running {
            self.finished = Some(status);
        }
        Ok(TreeTick { status, wrote_command: self.writer.is_some() })
    }

    fn halt_leaf(&mut self, id: usize) {
        let l = &mut self.leaves[id];
        if l.active {
            l.active = false;
            let node = l.node;
            if let LeafKind::Primitive(i) = l.kind {
                self.primitives[i].halt();
            }
            self.statuses.note(node, None);
        }
    }

    fn halt_untouched(&mut self) {
        for id in 0..self.leaves.len() {
            if self.leaves[id].active && self.leaves[id].last_cycle != self.cycle {
                self.halt_leaf(id);
            }
        }
    }

    fn halt_all(&mut self) {
        for id in 0..self.leaves.len() {
            self.halt_leaf(id);
        }
    }

    /// Restarts a segment: its running leaves are halted, its state rebuilt.
    fn restart_segment(&mut self, seg: usize) {
        for k in 0..self.segment_leaves[seg].len() {
            let id = self.segment_leaves[seg][k] as usize;
            self.halt_leaf(id);
        }
        if let Some(bt) = self.segments[seg].as_mut() {
            bt.reset_bt();
        }
    }

    fn tick_segment(&mut self, seg: usize, ctx: &TickContext<'_>, command: &mut Command) -> Status {
        let Some(mut bt) = self.segments[seg].take() else {
            return Status::Failure;
        };
        let event: Event = UpdateArgs { dt: ctx.dt_s }.into();
        let mut result = None;
        for _ in 0..2 {
            result = bt.tick(&event, &mut |args: ActionArgs<Event, u32>, _: &mut ()| {
                let s = self.tick_leaf(*args.action as usize, ctx, command);
                // Leaves that finish take no time, so a sequence moves on within the same cycle.
                let dt = if s == Status::Running { 0.0 } else { args.dt };
                (to_bonsai(s), dt)
            });
            if result.is_some() {
                break;
            }
            bt.reset_bt();
        }
        self.segments[seg] = Some(bt);
        result.map_or(Status::Failure, |(s, _)| from_bonsai(s))
    }

    fn fail(&mut self, id: usize, msg: String, source: Option<Cause>) -> Status {
        if self.error.is_none() {
            let n = &self.def.nodes[self.leaves[id].node];
            let leaf = match n.kind {
                NodeKind::Script { .. } => FailedLeaf::Script,
                NodeKind::Condition { .. } => FailedLeaf::Condition,
                _ => FailedLeaf::Primitive,
            };
            self.error =
                Some(NodeError { at: n.source.error(&n.path, msg), leaf, label: n.label.clone(), source });
        }
        Status::Failure
    }

    fn tick_leaf(&mut self, id: usize, ctx: &TickContext<'_>, command: &mut Command) -> Status {
        if self.error.is_some() {
            return Status::Failure;
        }
        let cycle = self.cycle;
        let l = &self.leaves[id];
        let continuing = l.active && (l.last_cycle + 1 == cycle || l.last_cycle == cycle);
        let kind = l.kind;
        self.leaves[id].last_cycle = cycle;
        if !continuing {
            self.leaves[id].started_s = ctx.time_s;
            self.leaves[id].tries = 0;
            match kind {
                LeafKind::Primitive(i) => {
                    let p = &mut self.primitives[i];
                    if let Err(e) = contain(|| p.start(ctx)) {
                        let label = self.def.nodes[self.leaves[id].node].label.clone();
                        return self.fail(
                            id,
                            format!("`{label}` failed to start: {}", Chain(&e)),
                            Some(Arc::new(e)),
                        );
                    }
                }
                LeafKind::Segment(s) | LeafKind::Timeout(s, _) | LeafKind::Retry(s, _) => {
                    self.restart_segment(s)
                }
                LeafKind::Condition(_) | LeafKind::Wait(_) => {}
            }
        }
        let elapsed = ctx.time_s - self.leaves[id].started_s;
        // Half a tick of slack so that `seconds: 0.005` means five ticks, not six, despite rounding.
        let due = |secs: f64| elapsed + 0.5 * ctx.dt_s >= secs;
        let status = match kind {
            LeafKind::Primitive(i) => {
                let p = &mut self.primitives[i];
                match contain(|| p.tick(ctx, command)) {
                    Ok(s) => {
                        self.writer = Some(id as u32);
                        s
                    }
                    Err(e) => {
                        let label = self.def.nodes[self.leaves[id].node].label.clone();
                        return self.fail(id, format!("`{label}` failed: {}", Chain(&e)), Some(Arc::new(e)));
                    }
                }
            }
            LeafKind::Condition(i) => match self.conditions[i].check() {
                Ok(true) => Status::Success,
                Ok(false) => Status::Failure,
                // The script's message is the whole error; it is shown at the node.
                Err(e) => return self.fail(id, e.message, None),
            },
            LeafKind::Segment(s) => self.tick_segment(s, ctx, command),
            LeafKind::Timeout(s, secs) => {
                if due(secs) {
                    Status::Failure
                } else {
                    self.tick_segment(s, ctx, command)
                }
            }
            LeafKind::Retry(s, tries) => match self.tick_segment(s, ctx, command) {
                Status::Failure => {
                    self.leaves[id].tries += 1;
                    if self.leaves[id].tries < tries {
                        self.restart_segment(s);
                        Status::Running
                    } else {
                        Status::Failure
                    }
                }
                other => other,
            },
            LeafKind::Wait(secs) => {
                if due(secs) {
                    Status::Success
                } else {
                    Status::Running
                }
            }
        };
        self.leaves[id].active = status == Status::Running;
        self.statuses.note(self.leaves[id].node, Some(status));
        status
    }
}
