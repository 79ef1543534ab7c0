//! A stop asked for from outside the control loop (Ctrl-C, an operator's button, another
//! thread): one flag that the executor checks every tick and a real-time driver's control
//! thread checks beside it.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// A shared stop flag. Clones share it; setting it is one atomic store, so a signal handler may
/// call [`StopRequest::request`].
#[derive(Clone, Debug, Default)]
pub struct StopRequest(Arc<AtomicBool>);

impl StopRequest {
    /// A flag that is not set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Asks every holder to stop: the running trial ends through the executor's defined stop
    /// (hold the pose, ramp the feed-forward to zero) with [`crate::safety::Fault::StopRequested`].
    pub fn request(&self) {
        self.0.store(true, Ordering::Release);
    }

    /// Whether a stop was asked for.
    pub fn is_requested(&self) -> bool {
        self.0.load(Ordering::Acquire)
    }

    /// Clears the flag (before a new run).
    pub fn clear(&self) {
        self.0.store(false, Ordering::Release);
    }
}
