//! A policy behind a wall-clock deadline, for virtual time: its calls run on a thread of their
//! own, so a call that never returns ends the trial as a fault instead of hanging the run. The
//! results stay deterministic: what the policy returns does not depend on the thread, and the
//! simulated latency is the configured rate or the call's own measured time.

use crate::observation::PolicyInput;
use crate::plugin::{PluginError, contain};
use crate::policy::{Policy, PolicyContext, PolicyOutput};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

enum Request {
    Act(PolicyInput, PolicyContext),
    Reset(u64),
}

enum Reply {
    Act(Result<PolicyOutput, PluginError>, Duration),
    Reset,
}

/// One request slot and one reply slot, each a mutex and a condition variable. Unlike a
/// channel, whose waker lists grow the first time a receiver blocks (an allocation that lands
/// in the 1 kHz loop whenever the policy is slower than the tick), these never allocate after
/// construction.
#[derive(Default)]
struct Slots {
    request: Mutex<Option<Request>>,
    request_ready: Condvar,
    reply: Mutex<Option<Reply>>,
    reply_ready: Condvar,
    closed: AtomicBool,
}

/// A poisoned slot only means a panic elsewhere while holding it: the value is still usable.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// Why a guarded call gave no action.
#[derive(Debug)]
pub enum CallError {
    /// The call did not return within the deadline; the policy is lost.
    Stalled(Duration),
    /// The policy was lost to an earlier stall.
    Lost,
    /// The policy returned an error (or panicked, contained).
    Failed(PluginError),
}

/// The policy, on a thread of its own, or lost to a stall.
pub struct PolicyWorker {
    slots: Arc<Slots>,
    handle: Option<JoinHandle<Box<dyn Policy>>>,
    lost: bool,
}

impl PolicyWorker {
    /// Moves `policy` onto its thread. `None` when no thread can be started.
    pub fn start(mut policy: Box<dyn Policy>) -> Option<Self> {
        let slots = Arc::new(Slots::default());
        let shared = slots.clone();
        let handle = std::thread::Builder::new()
            .name("tacdiff-policy-virtual".into())
            .spawn(move || {
                loop {
                    let req = {
                        let mut g = lock(&shared.request);
                        loop {
                            if let Some(r) = g.take() {
                                break Some(r);
                            }
                            if shared.closed.load(Ordering::Acquire) {
                                break None;
                            }
                            g = shared.request_ready.wait(g).unwrap_or_else(|p| p.into_inner());
                        }
                    };
                    let Some(req) = req else { break };
                    let reply = match req {
                        Request::Act(input, context) => {
                            let t0 = Instant::now();
                            let a = contain(|| policy.act_at(&input, &context));
                            Reply::Act(a, t0.elapsed())
                        }
                        Request::Reset(seed) => {
                            let _ = contain(|| {
                                policy.reset(seed);
                                Ok(())
                            });
                            Reply::Reset
                        }
                    };
                    *lock(&shared.reply) = Some(reply);
                    shared.reply_ready.notify_one();
                }
                policy
            })
            .ok()?;
        Some(Self { slots, handle: Some(handle), lost: false })
    }

    /// Whether an earlier stall lost the policy.
    pub fn is_lost(&self) -> bool {
        self.lost
    }

    fn call(&mut self, req: Request, deadline: Duration) -> Result<Reply, CallError> {
        if self.lost {
            return Err(CallError::Lost);
        }
        if self.handle.as_ref().is_none_or(|h| h.is_finished()) {
            self.lost = true;
            return Err(CallError::Lost);
        }
        *lock(&self.slots.request) = Some(req);
        self.slots.request_ready.notify_one();
        let g = lock(&self.slots.reply);
        let (mut g, timeout) = self
            .slots
            .reply_ready
            .wait_timeout_while(g, deadline, |r| r.is_none())
            .unwrap_or_else(|p| p.into_inner());
        match g.take() {
            Some(r) => Ok(r),
            None if timeout.timed_out() => {
                // The thread is still inside the call: leave it there, it owns the policy.
                self.lost = true;
                self.handle = None;
                Err(CallError::Stalled(deadline))
            }
            None => {
                self.lost = true;
                Err(CallError::Lost)
            }
        }
    }

    /// One action in `context` (the policy's clock, the pose), and the time the policy itself
    /// took.
    pub fn act(
        &mut self,
        input: &PolicyInput,
        context: &PolicyContext,
        deadline: Duration,
    ) -> Result<(PolicyOutput, Duration), CallError> {
        match self.call(Request::Act(*input, *context), deadline)? {
            Reply::Act(Ok(a), took) => Ok((a, took)),
            Reply::Act(Err(e), _) => Err(CallError::Failed(e)),
            Reply::Reset => Err(CallError::Lost),
        }
    }

    /// Reseeds the policy.
    pub fn reset(&mut self, seed: u64, deadline: Duration) -> Result<(), CallError> {
        match self.call(Request::Reset(seed), deadline)? {
            Reply::Reset => Ok(()),
            Reply::Act(..) => Err(CallError::Lost),
        }
    }

    /// Stops the thread and gives the policy back (none if it was lost).
    pub fn into_policy(mut self) -> Option<Box<dyn Policy>> {
        self.close();
        if self.lost {
            return None;
        }
        self.handle.take().and_then(|h| h.join().ok())
    }

    /// Asks the thread to end once it is back from its current call (if any).
    fn close(&self) {
        self.slots.closed.store(true, Ordering::Release);
        // Under the request lock, so the thread cannot miss the wake-up between its check and
        // its wait.
        let _g = lock(&self.slots.request);
        self.slots.request_ready.notify_one();
    }
}

impl Drop for PolicyWorker {
    fn drop(&mut self) {
        self.close();
    }
}
