//! Every node's status and the changes of the last cycle, for recordings (a person scrubbing a
//! trial wants to see which node ran, finished or was halted when).
//!
//! Fixed capacity: made when the tree is built, cleared (never grown) each cycle, so the 1 kHz
//! tick stays allocation-free. A cycle that changes more nodes than the capacity counts the rest
//! in [`StatusLog::dropped`].

use crate::primitive::Status;

/// One node's new status after a cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StatusChange {
    /// Index into [`super::TreeDef::nodes`].
    pub node: u32,
    /// The status it returned; `None` when it was halted (idle again).
    pub status: Option<Status>,
}

/// Current status per node and this cycle's changes.
#[derive(Clone, Debug, Default)]
pub(crate) struct StatusLog {
    current: Vec<Option<Status>>,
    changes: Vec<StatusChange>,
    dropped: u64,
}

impl StatusLog {
    /// Room for a tree of `nodes` nodes: each node can change a few times in one cycle (a
    /// sequence that is rebuilt and re-ticked, a restart after a halt).
    pub(crate) fn new(nodes: usize) -> Self {
        Self { current: vec![None; nodes], changes: Vec::with_capacity(4 * nodes + 8), dropped: 0 }
    }

    /// Starts a cycle: forgets the last cycle's changes.
    pub(crate) fn begin_cycle(&mut self) {
        self.changes.clear();
    }

    /// Records `node`'s status when it differs from the one it had.
    pub(crate) fn note(&mut self, node: usize, status: Option<Status>) {
        let Some(slot) = self.current.get_mut(node) else {
            return;
        };
        if *slot == status {
            return;
        }
        *slot = status;
        if self.changes.len() < self.changes.capacity() {
            self.changes.push(StatusChange { node: node as u32, status });
        } else {
            self.dropped += 1;
        }
    }

    /// Every node idle, nothing recorded (a new trial).
    pub(crate) fn reset(&mut self) {
        self.current.iter_mut().for_each(|s| *s = None);
        self.changes.clear();
        self.dropped = 0;
    }

    /// The changes of the last cycle, in the order they happened.
    pub(crate) fn changes(&self) -> &[StatusChange] {
        &self.changes
    }

    /// Changes that did not fit since the last reset.
    pub(crate) fn dropped(&self) -> u64 {
        self.dropped
    }
}
