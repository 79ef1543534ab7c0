//! The tree's changes of leaf and phase during a trial, kept in preallocated room so that the
//! 1 kHz loop only copies; logs and reports name them after the trial.

/// The command passed to another leaf, or the same leaf reported another phase.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    /// Trial time of the first tick in the new state [s].
    pub time_s: f64,
    /// Leaf index (see [`super::Trace::leaf_labels`]).
    pub leaf: u32,
    /// The primitive's sub-phase (`""`: none).
    pub phase: &'static str,
}

/// A trial's transitions, in order. `note` never reallocates: past the capacity they are
/// counted in `dropped`.
#[derive(Clone, Debug, Default)]
pub struct Transitions {
    rows: Vec<Transition>,
    dropped: u64,
}

impl Transitions {
    /// Room for `n` transitions.
    pub fn with_capacity(n: usize) -> Self {
        Self { rows: Vec::with_capacity(n), dropped: 0 }
    }

    /// Empties it, keeping its room.
    pub fn clear(&mut self) {
        self.rows.clear();
        self.dropped = 0;
    }

    /// Records `(leaf, phase)` at `time_s` when it differs from the last one recorded.
    pub fn note(&mut self, time_s: f64, leaf: u32, phase: &'static str) {
        if self.rows.last().is_some_and(|l| l.leaf == leaf && l.phase == phase) {
            return;
        }
        if self.rows.len() < self.rows.capacity() {
            self.rows.push(Transition { time_s, leaf, phase });
        } else {
            self.dropped += 1;
        }
    }

    /// The transitions recorded.
    pub fn rows(&self) -> &[Transition] {
        &self.rows
    }

    /// Transitions that did not fit.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_changes_are_kept_and_the_room_is_never_exceeded() {
        let mut t = Transitions::with_capacity(2);
        t.note(0.0, 0, "");
        t.note(0.001, 0, "");
        t.note(0.5, 1, "wiggle");
        t.note(0.6, 1, "push");
        assert_eq!(t.rows().len(), 2);
        assert_eq!(t.rows()[1], Transition { time_s: 0.5, leaf: 1, phase: "wiggle" });
        assert_eq!(t.dropped(), 1);
        t.clear();
        assert!(t.rows().is_empty() && t.dropped() == 0);
    }
}
