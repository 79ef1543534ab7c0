//! Running a policy at its own rate beside the 1 kHz loop, in either clock.
//!
//! - **Virtual time** (simulation): an inference started at time t with observation o(t) is
//!   delivered at t + latency, where the latency is the wall-clock time the inference took
//!   (measured) or 1 / rate for a configured rate. The next inference starts at delivery with
//!   the observation of that tick. Until then F_df holds its last value. With a configured rate
//!   this reproduces the paper's frequency misalignment exactly and deterministically.
//! - **Real time**: the policy runs on its own thread as fast as it can; the loop publishes the
//!   latest observation and reads the latest action through lock-free slots.

use super::slot::SeqSlot;
use crate::observation::PolicyInput;
use crate::plugin::{PluginError, contain};
use crate::policy::Policy;
use crate::spatial::Wrench;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Instant;

/// How long an inference takes in virtual time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PolicyTiming {
    /// The wall-clock time the inference really took (not reproducible across machines).
    Measured,
    /// A fixed rate [Hz]: each inference takes 1 / rate seconds (reproducible).
    RateHz(f64),
}

fn to_wrench(a: &[f32; 6]) -> Wrench {
    Wrench::from_fn(|i, _| a[i] as f64)
}

/// The virtual-time runner.
pub struct VirtualPolicy {
    timing: PolicyTiming,
    pending: Option<(f64, Wrench)>,
    latest: Wrench,
    /// Inferences completed.
    pub inferences: u64,
}

impl VirtualPolicy {
    /// A runner with the given timing.
    pub fn new(timing: PolicyTiming) -> Self {
        Self { timing, pending: None, latest: Wrench::zeros(), inferences: 0 }
    }

    /// New trial: nothing pending, F_df = 0.
    pub fn reset(&mut self) {
        self.pending = None;
        self.latest = Wrench::zeros();
        self.inferences = 0;
    }

    /// F_df at `now_s`, starting a new inference on `input` when the last one has been
    /// delivered. A non-finite input is refused: the policy is not called.
    pub fn tick(
        &mut self,
        policy: &mut dyn Policy,
        now_s: f64,
        input: &PolicyInput,
    ) -> Result<Wrench, PluginError> {
        if let Some((due, a)) = self.pending
            && now_s + 1e-9 >= due
        {
            self.latest = a;
            self.pending = None;
        }
        if self.pending.is_none() {
            if input.iter().any(|x| !x.is_finite()) {
                return Err(PluginError::Failed(
                    "observation is not finite; the policy was not called".into(),
                ));
            }
            let t0 = Instant::now();
            let a = contain(|| policy.act(input))?;
            if a.iter().any(|x| !x.is_finite()) {
                return Err(PluginError::Failed(format!("policy returned a non-finite action {a:?}")));
            }
            let latency = match self.timing {
                PolicyTiming::Measured => t0.elapsed().as_secs_f64(),
                PolicyTiming::RateHz(hz) => 1.0 / hz,
            };
            self.inferences += 1;
            self.pending = Some((now_s + latency, to_wrench(&a)));
        }
        Ok(self.latest)
    }
}

/// The real-time runner: a thread owning the policy.
pub struct RealtimePolicy {
    input: Arc<SeqSlot<36>>,
    output: Arc<SeqSlot<6>>,
    stop: Arc<AtomicBool>,
    failed: Arc<AtomicBool>,
    error: Arc<Mutex<Option<PluginError>>>,
    handle: Option<JoinHandle<Box<dyn Policy>>>,
    latest: Wrench,
}

impl RealtimePolicy {
    /// Starts the thread. It waits for the first observation, then infers in a loop.
    pub fn start(mut policy: Box<dyn Policy>) -> Self {
        let input = Arc::new(SeqSlot::<36>::default());
        let output = Arc::new(SeqSlot::<6>::default());
        let stop = Arc::new(AtomicBool::new(false));
        let failed = Arc::new(AtomicBool::new(false));
        let error = Arc::new(Mutex::new(None));
        let (i, o, s, f, e) = (input.clone(), output.clone(), stop.clone(), failed.clone(), error.clone());
        let handle = std::thread::Builder::new()
            .name("tacdiff-policy".into())
            .spawn(move || {
                while !s.load(Ordering::Relaxed) {
                    let obs = match i.read() {
                        Some((v, n)) if n > 0 => v,
                        _ => {
                            std::thread::sleep(std::time::Duration::from_micros(100));
                            continue;
                        }
                    };
                    if obs.iter().any(|x| !x.is_finite()) {
                        std::thread::sleep(std::time::Duration::from_micros(100));
                        continue;
                    }
                    match contain(|| policy.act(&obs)) {
                        Ok(a) if a.iter().all(|x| x.is_finite()) => o.write(&a),
                        Ok(a) => {
                            if let Ok(mut g) = e.lock() {
                                *g = Some(PluginError::Failed(format!(
                                    "policy returned a non-finite action {a:?}"
                                )));
                            }
                            f.store(true, Ordering::Release);
                            break;
                        }
                        Err(err) => {
                            if let Ok(mut g) = e.lock() {
                                *g = Some(err);
                            }
                            f.store(true, Ordering::Release);
                            break;
                        }
                    }
                }
                policy
            })
            .ok();
        Self { input, output, stop, failed, error, handle, latest: Wrench::zeros() }
    }

    /// Publishes the observation and returns the latest F_df (zero before the first action).
    pub fn tick(&mut self, input: &PolicyInput) -> Result<Wrench, PluginError> {
        if self.handle.is_none() {
            return Err(PluginError::Failed("the policy thread could not be started".into()));
        }
        if self.failed.load(Ordering::Acquire) {
            let e = self.error.try_lock().ok().and_then(|g| g.clone());
            return Err(e.unwrap_or_else(|| PluginError::Failed("policy thread failed".into())));
        }
        self.input.write(input);
        if let Some((a, n)) = self.output.read()
            && n > 0
        {
            self.latest = to_wrench(&a);
        }
        Ok(self.latest)
    }

    /// Stops the thread and gives the policy back.
    pub fn stop(mut self) -> Option<Box<dyn Policy>> {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.take().and_then(|h| h.join().ok())
    }
}
