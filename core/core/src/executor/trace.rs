//! A preallocated per-tick trace of one trial: what the recorder writes to disk and plots draw.

use crate::observation::OBSERVATION_LEN;
use crate::primitive::Status;

/// One control tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TraceRow {
    /// Trial time [s].
    pub time_s: f64,
    /// The observation o (18 values, reference order).
    pub observation: [f64; OBSERVATION_LEN],
    /// The feed-forward wrench actually commanded, F_ff, TCP frame [N, Nm].
    pub feed_forward: [f64; 6],
    /// The policy's latest raw output F_df when a policy is the source, else F_ff.
    pub policy_output: [f64; 6],
    /// The whole commanded Cartesian wrench F_cmd as sent (feed-forward + spring + damper +
    /// inertia, after the safety clamp), TCP frame [N, Nm].
    pub wrench: [f64; 6],
    /// Leaf index of the primitive that wrote the command (-1: the executor held or stopped).
    pub leaf: i32,
    /// Sub-phase the primitive reported (`""`: none, see [`crate::primitive::Primitive::phase`]).
    pub phase: &'static str,
    /// Depth along the nominal hole axis [m].
    pub depth_m: f64,
    /// TCP position in the base frame [m].
    pub position_m: [f64; 3],
    /// TCP pose in the nominal hole frame: position [m], rotation vector [rad].
    pub hole_pose: [f64; 6],
    /// Diagonal of the commanded stiffness K, in the frame of the set-point: [N/m] x3,
    /// [Nm/rad] x3.
    pub stiffness: [f64; 6],
    /// The equivalent action a_eq, TCP frame [N, Nm], when the executor has a reference
    /// ([`super::Executor::set_equivalent_reference`]): the feed-forward under which the
    /// reference primitive's own spring-damper sends this tick's commanded wrench. NaN where
    /// the reference failed.
    pub equivalent_action: Option<[f64; 6]>,
}

/// A tree node's status changed on a tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TraceStatus {
    /// Index of the row (tick) it happened on, into [`Trace::rows`].
    pub row: u32,
    /// The node, an index into [`Trace::node_labels`].
    pub node: u32,
    /// Its new status; `None` when it was halted.
    pub status: Option<Status>,
}

/// All rows of a trial. Capacity is reserved before the loop; `push` never reallocates and
/// drops rows past the capacity (counted in `dropped`).
#[derive(Clone, Debug, Default)]
pub struct Trace {
    /// The rows.
    pub rows: Vec<TraceRow>,
    /// Labels of the tree's leaves, indexed by [`TraceRow::leaf`].
    pub leaf_labels: Vec<String>,
    /// Rows that did not fit.
    pub dropped: u64,
    /// The tree's node status changes, in tick order (capacity reserved like the rows').
    pub statuses: Vec<TraceStatus>,
    /// Label and place (`approach-contact.yaml root.sequence[1]`) of every tree node, by node
    /// index.
    pub node_labels: Vec<(String, String)>,
    /// Status changes that did not fit (the trace's or the tree's fixed room).
    pub statuses_dropped: u64,
}

impl Trace {
    /// A trace with room for `ticks` rows.
    pub fn with_capacity(ticks: usize) -> Self {
        Self {
            rows: Vec::with_capacity(ticks),
            leaf_labels: Vec::new(),
            dropped: 0,
            statuses: Vec::with_capacity(ticks),
            node_labels: Vec::new(),
            statuses_dropped: 0,
        }
    }

    /// Adds a row without reallocating.
    pub fn push(&mut self, row: TraceRow) {
        if self.rows.len() < self.rows.capacity() {
            self.rows.push(row);
        } else {
            self.dropped += 1;
        }
    }

    /// Adds a status change without reallocating.
    pub fn push_status(&mut self, change: TraceStatus) {
        if self.statuses.len() < self.statuses.capacity() {
            self.statuses.push(change);
        } else {
            self.statuses_dropped += 1;
        }
    }

    /// Empties it, keeping its capacity.
    pub fn clear(&mut self) {
        self.rows.clear();
        self.dropped = 0;
        self.statuses.clear();
        self.statuses_dropped = 0;
    }

    /// Label of a row's primitive (`hold` when the executor held).
    pub fn label(&self, row: &TraceRow) -> &str {
        usize::try_from(row.leaf).ok().and_then(|i| self.leaf_labels.get(i)).map_or("hold", |s| s.as_str())
    }

    /// A row's phase: the primitive's sub-phase, or its label when it reports none (`hold` when
    /// the executor held), so that every row names a phase.
    pub fn phase_label<'a>(&'a self, row: &'a TraceRow) -> &'a str {
        if row.phase.is_empty() { self.label(row) } else { row.phase }
    }
}
