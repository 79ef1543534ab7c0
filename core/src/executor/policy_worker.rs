//! A policy behind a wall-clock deadline, for virtual time: its calls run on a thread of their
//! own, so a call that never returns ends the trial as a fault instead of hanging the run. The
//! results stay deterministic: what the policy returns does not depend on the thread, and the
//! simulated latency is the configured rate or the call's own measured time.

use crate::observation::PolicyInput;
use crate::plugin::{PluginError, contain};
use crate::policy::{Policy, PolicyOutput};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

enum Request {
    Act(PolicyInput, f64),
    Reset(u64),
}

enum Reply {
    Act(Result<PolicyOutput, PluginError>, Duration),
    Reset,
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
    tx: SyncSender<Request>,
    rx: Receiver<Reply>,
    handle: Option<JoinHandle<Box<dyn Policy>>>,
    lost: bool,
}

impl PolicyWorker {
    /// Moves `policy` onto its thread. `None` when no thread can be started.
    pub fn start(mut policy: Box<dyn Policy>) -> Option<Self> {
        // Capacity 1 each way: the channels allocate here, never per call.
        let (tx, requests) = sync_channel::<Request>(1);
        let (replies, rx) = sync_channel::<Reply>(1);
        let handle = std::thread::Builder::new()
            .name("tacdiff-policy-virtual".into())
            .spawn(move || {
                while let Ok(req) = requests.recv() {
                    let reply = match req {
                        Request::Act(input, clock_s) => {
                            let t0 = Instant::now();
                            let a = contain(|| policy.act_at(&input, clock_s));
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
                    if replies.send(reply).is_err() {
                        break;
                    }
                }
                policy
            })
            .ok()?;
        Some(Self { tx, rx, handle: Some(handle), lost: false })
    }

    /// Whether an earlier stall lost the policy.
    pub fn is_lost(&self) -> bool {
        self.lost
    }

    fn call(&mut self, req: Request, deadline: Duration) -> Result<Reply, CallError> {
        if self.lost {
            return Err(CallError::Lost);
        }
        if self.tx.send(req).is_err() {
            self.lost = true;
            return Err(CallError::Lost);
        }
        match self.rx.recv_timeout(deadline) {
            Ok(r) => Ok(r),
            Err(RecvTimeoutError::Timeout) => {
                // The thread is still inside the call: leave it there, it owns the policy.
                self.lost = true;
                self.handle = None;
                Err(CallError::Stalled(deadline))
            }
            Err(RecvTimeoutError::Disconnected) => {
                self.lost = true;
                Err(CallError::Lost)
            }
        }
    }

    /// One action at the policy's clock `clock_s` [s], and the time the policy itself took.
    pub fn act(
        &mut self,
        input: &PolicyInput,
        clock_s: f64,
        deadline: Duration,
    ) -> Result<(PolicyOutput, Duration), CallError> {
        match self.call(Request::Act(*input, clock_s), deadline)? {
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
    pub fn into_policy(self) -> Option<Box<dyn Policy>> {
        let Self { tx, rx, handle, lost } = self;
        drop(tx);
        drop(rx);
        if lost {
            return None;
        }
        handle.and_then(|h| h.join().ok())
    }
}
