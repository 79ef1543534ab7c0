//! Running a policy at its own rate beside the 1 kHz loop, in either clock.
//!
//! - **Virtual time** (simulation): an inference started at time t with observation o(t) is
//!   delivered at t + latency, where the latency is the wall-clock time the inference took
//!   (measured) or 1 / rate for a configured rate. The next inference starts at delivery with
//!   the observation of that tick. Until then F_df holds its last value. With a configured rate
//!   this reproduces the paper's frequency misalignment exactly and deterministically.
//!   A configured rate at or above the control rate (1 / rate <= one control period) is the
//!   exception: the action computed from the observation of tick k is used in tick k, so that
//!   a 1 kHz policy is called once per tick and its first action acts on the first policy
//!   tick. Delivering it at t + 1 / rate would apply every action one tick late and leave
//!   F_df = 0 on the first tick, which a policy that answers every tick never asked for.
//! - **Real time**: the policy runs on its own thread as fast as it can; the loop publishes the
//!   latest observation and reads the latest action through lock-free slots.

use super::policy_worker::{CallError, PolicyWorker};
use super::slot::SeqSlot;
use crate::observation::POSE_LEN;
use crate::observation::PolicyInput;
use crate::plugin::{PluginError, contain};
use crate::policy::{Policy, PolicyContext};
use crate::spatial::Wrench;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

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

/// Why the policy gave no usable action this tick.
#[derive(Debug)]
pub enum PolicyStop {
    /// A call outlived the inference deadline (virtual time) [s waited].
    Stalled(f64),
    /// The policy was lost to a stall in an earlier trial.
    Lost,
    /// Real time: the latest action is older than the action-age limit [s].
    Stale(f64),
    /// The observation handed to the policy was not finite; it was not called.
    BadInput,
    /// The policy returned a non-finite action (axis).
    NonFinite(u8),
    /// The policy reported an error.
    Failed(PluginError),
}

/// The virtual-time runner.
pub struct VirtualPolicy {
    timing: PolicyTiming,
    period_s: f64,
    pending: Option<(f64, Wrench)>,
    latest: Wrench,
    /// Time of the first call since the hand-over [s]: the policy's clock counts from it.
    first_call_s: Option<f64>,
    /// Inferences completed.
    pub inferences: u64,
    /// Wall-clock time spent inside the policy during the current tick [ns] (so overruns count
    /// only the executor's own work).
    pub policy_ns: u64,
}

impl VirtualPolicy {
    /// A runner with the given timing beside a control loop of period `period_s` [s].
    pub fn new(timing: PolicyTiming, period_s: f64) -> Self {
        Self {
            timing,
            period_s,
            pending: None,
            latest: Wrench::zeros(),
            first_call_s: None,
            inferences: 0,
            policy_ns: 0,
        }
    }

    /// Whether an action is used in the tick whose observation it was computed from (a
    /// configured rate at or above the control rate).
    pub fn same_tick(&self) -> bool {
        // 1e-9 s absorbs the rounding of 1 / rate against the period.
        matches!(self.timing, PolicyTiming::RateHz(hz) if 1.0 / hz <= self.period_s + 1e-9)
    }

    /// New trial: nothing pending, F_df = 0.
    pub fn reset(&mut self) {
        self.hand_over();
        self.inferences = 0;
        self.policy_ns = 0;
    }

    /// A primitive takes the policy on again (a retried `policy_insert`): the clock restarts
    /// and an action still in flight from the last engagement is dropped, so the policy starts
    /// from the state its demonstrations start from. The first hand-over of a trial changes
    /// nothing: [`VirtualPolicy::reset`] left the same state.
    pub fn hand_over(&mut self) {
        self.pending = None;
        self.latest = Wrench::zeros();
        self.first_call_s = None;
    }

    /// F_df at `now_s`, starting a new inference on `input` (and `context`, whose clock this
    /// runner sets) when the last one has been delivered. A non-finite input is refused: the
    /// policy is not called.
    pub fn tick(
        &mut self,
        policy: &mut PolicyWorker,
        deadline: Duration,
        now_s: f64,
        input: &PolicyInput,
        context: &PolicyContext,
    ) -> Result<Wrench, PolicyStop> {
        self.policy_ns = 0;
        if let Some((due, a)) = self.pending
            && now_s + 1e-9 >= due
        {
            self.latest = a;
            self.pending = None;
        }
        if self.pending.is_none() {
            if input.iter().chain(&context.pose).chain(&context.pose_prev).any(|x| !x.is_finite()) {
                return Err(PolicyStop::BadInput);
            }
            let clock_s = now_s - *self.first_call_s.get_or_insert(now_s);
            let tick = (clock_s / self.period_s).round() as u64;
            let context = PolicyContext { clock_s, tick, ..*context };
            let (a, took) = policy.act(input, &context, deadline).map_err(|e| match e {
                CallError::Stalled(d) => PolicyStop::Stalled(d.as_secs_f64()),
                CallError::Lost => PolicyStop::Lost,
                CallError::Failed(e) => PolicyStop::Failed(e),
            })?;
            self.policy_ns = took.as_nanos() as u64;
            if let Some(axis) = a.iter().position(|x| !x.is_finite()) {
                return Err(PolicyStop::NonFinite(axis as u8));
            }
            let latency = match self.timing {
                PolicyTiming::Measured => took.as_secs_f64(),
                PolicyTiming::RateHz(hz) => 1.0 / hz,
            };
            self.inferences += 1;
            if self.same_tick() {
                self.latest = to_wrench(&a);
            } else {
                self.pending = Some((now_s + latency, to_wrench(&a)));
            }
        }
        Ok(self.latest)
    }
}

/// Values of the real-time runner's input slot: the 36 inputs, then the pose now and 6 ticks
/// back.
const RT_INPUT_LEN: usize = 36 + 2 * POSE_LEN;

/// The real-time runner: a thread owning the policy.
pub struct RealtimePolicy {
    input: Arc<SeqSlot<RT_INPUT_LEN>>,
    output: Arc<SeqSlot<6>>,
    stop: Arc<AtomicBool>,
    /// Hand-overs so far: the thread restarts the policy's clock when it changes.
    hand_overs: Arc<AtomicU64>,
    failed: Arc<AtomicBool>,
    error: Arc<Mutex<Option<PluginError>>>,
    handle: Option<JoinHandle<Box<dyn Policy>>>,
    latest: Wrench,
    version: u64,
    age_ticks: u64,
}

impl RealtimePolicy {
    /// Starts the thread. It waits for the first observation, then infers in a loop.
    pub fn start(mut policy: Box<dyn Policy>) -> Self {
        let input = Arc::new(SeqSlot::<RT_INPUT_LEN>::default());
        let output = Arc::new(SeqSlot::<6>::default());
        let stop = Arc::new(AtomicBool::new(false));
        let hand_overs = Arc::new(AtomicU64::new(0));
        let failed = Arc::new(AtomicBool::new(false));
        let error = Arc::new(Mutex::new(None));
        let (i, o, s, f, e) = (input.clone(), output.clone(), stop.clone(), failed.clone(), error.clone());
        let h = hand_overs.clone();
        let handle = std::thread::Builder::new()
            .name("tacdiff-policy".into())
            .spawn(move || {
                // The policy's clock: wall-clock seconds since the first observation after
                // the latest hand-over.
                let mut first: Option<std::time::Instant> = None;
                let mut seen_hand_overs = 0;
                while !s.load(Ordering::Relaxed) {
                    let n = h.load(Ordering::Acquire);
                    if n != seen_hand_overs {
                        seen_hand_overs = n;
                        first = None;
                    }
                    let (slot, version) = match i.read() {
                        Some((v, n)) if n > 0 => (v, n),
                        _ => {
                            std::thread::sleep(std::time::Duration::from_micros(100));
                            continue;
                        }
                    };
                    if slot.iter().any(|x| !x.is_finite()) {
                        std::thread::sleep(std::time::Duration::from_micros(100));
                        continue;
                    }
                    let clock_s = first.get_or_insert_with(std::time::Instant::now).elapsed().as_secs_f64();
                    // The slot is written once per control tick: its version numbers them.
                    let (obs, context) = split_slot(&slot, clock_s, version - 1);
                    match contain(|| policy.act_at(&obs, &context)) {
                        // A non-finite action is handed on as it is: the executor's checks
                        // see it and stop the trial.
                        Ok(a) => o.write(&a),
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
        Self {
            input,
            output,
            stop,
            hand_overs,
            failed,
            error,
            handle,
            latest: Wrench::zeros(),
            version: 0,
            age_ticks: 0,
        }
    }

    /// A primitive takes the policy on again: the thread restarts the policy's clock at its
    /// next observation, and F_df is zero until an action arrives. An action already being
    /// computed from the last engagement may still arrive first (at most one inference old).
    pub fn hand_over(&mut self) {
        self.hand_overs.fetch_add(1, Ordering::Release);
        self.latest = Wrench::zeros();
        self.age_ticks = 0;
    }

    /// Publishes the observation (and the poses of `context`) and returns the latest F_df
    /// (zero before the first action). An action older than `max_age_ticks` control ticks
    /// (counted from the first call, so a policy that never answers trips too) stops the trial.
    pub fn tick(
        &mut self,
        input: &PolicyInput,
        context: &PolicyContext,
        max_age_ticks: u64,
    ) -> Result<Wrench, PolicyStop> {
        if self.handle.is_none() {
            return Err(PolicyStop::Failed(PluginError::failed("the policy thread could not be started")));
        }
        if self.failed.load(Ordering::Acquire) {
            let e = self.error.try_lock().ok().and_then(|g| g.clone());
            return Err(PolicyStop::Failed(e.unwrap_or_else(|| PluginError::failed("policy thread failed"))));
        }
        let mut slot = [0.0f32; RT_INPUT_LEN];
        slot[..36].copy_from_slice(input);
        slot[36..36 + POSE_LEN].copy_from_slice(&context.pose);
        slot[36 + POSE_LEN..].copy_from_slice(&context.pose_prev);
        self.input.write(&slot);
        match self.output.read() {
            Some((a, n)) if n > 0 && n != self.version => {
                self.latest = to_wrench(&a);
                self.version = n;
                self.age_ticks = 0;
            }
            _ => self.age_ticks += 1,
        }
        if let Some(axis) = self.latest.iter().position(|x| !x.is_finite()) {
            return Err(PolicyStop::NonFinite(axis as u8));
        }
        if self.age_ticks > max_age_ticks {
            return Err(PolicyStop::Stale(self.age_ticks as f64));
        }
        Ok(self.latest)
    }

    /// Stops the thread and gives the policy back; `None` when it does not stop within 2 s
    /// (a policy stuck inside `act` is left behind rather than hang the caller).
    pub fn stop(mut self) -> Option<Box<dyn Policy>> {
        self.stop.store(true, Ordering::Relaxed);
        let h = self.handle.take()?;
        let t0 = std::time::Instant::now();
        while !h.is_finished() {
            if t0.elapsed() > Duration::from_secs(2) {
                return None;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        h.join().ok()
    }
}

/// The policy input and context of a real-time input slot, at the policy's clock `clock_s` and
/// the slot's control tick `tick`.
fn split_slot(slot: &[f32; RT_INPUT_LEN], clock_s: f64, tick: u64) -> (PolicyInput, PolicyContext) {
    let mut obs = [0.0f32; 36];
    obs.copy_from_slice(&slot[..36]);
    let mut context = PolicyContext { clock_s, tick, ..PolicyContext::default() };
    context.pose.copy_from_slice(&slot[36..36 + POSE_LEN]);
    context.pose_prev.copy_from_slice(&slot[36 + POSE_LEN..]);
    (obs, context)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Answers with 1 + the first input value, so each action names the tick it was computed in.
    struct Echo;

    impl Policy for Echo {
        fn reset(&mut self, _seed: u64) {}
        fn act(&mut self, input: &PolicyInput) -> Result<[f32; 6], PluginError> {
            Ok([1.0 + input[0], 0.0, 0.0, 0.0, 0.0, 0.0])
        }
    }

    /// F_df x over ticks 0..n at `timing`, tick k observing the value k.
    fn run(timing: PolicyTiming, n: usize) -> Vec<f64> {
        let mut w = PolicyWorker::start(Box::new(Echo)).expect("worker starts");
        let mut r = VirtualPolicy::new(timing, 1e-3);
        r.reset();
        let deadline = Duration::from_secs(5);
        (0..n)
            .map(|k| {
                let mut input = [0.0; 36];
                input[0] = k as f32;
                r.tick(&mut w, deadline, k as f64 * 1e-3, &input, &PolicyContext::default()).expect("acts")[0]
            })
            .collect()
    }

    /// Answers with the context's tick number and the policy's clock [s].
    struct ContextEcho;

    impl Policy for ContextEcho {
        fn reset(&mut self, _seed: u64) {}
        fn act(&mut self, _input: &PolicyInput) -> Result<[f32; 6], PluginError> {
            Ok([f32::NAN; 6])
        }
        fn act_at(&mut self, _input: &PolicyInput, context: &PolicyContext) -> Result<[f32; 6], PluginError> {
            Ok([context.tick as f32, context.clock_s as f32, 0.0, 0.0, 0.0, 0.0])
        }
    }

    #[test]
    fn the_context_numbers_the_control_ticks_from_the_first_policy_tick() {
        // Virtual time, 500 Hz: inferences start at ticks 0, 2, 4 of the policy's clock
        // (control ticks 10, 12, 14), each delivered two ticks later.
        let mut w = PolicyWorker::start(Box::new(ContextEcho)).expect("worker starts");
        let mut r = VirtualPolicy::new(PolicyTiming::RateHz(500.0), 1e-3);
        r.reset();
        let f: Vec<f64> = (10..17)
            .map(|k| {
                r.tick(&mut w, Duration::from_secs(5), k as f64 * 1e-3, &[0.0; 36], &PolicyContext::default())
                    .expect("acts")[0]
            })
            .collect();
        assert_eq!(f, vec![0.0, 0.0, 0.0, 0.0, 2.0, 2.0, 4.0]);
        // Real time: the input slot's version numbers the ticks the loop published.
        let mut rt = RealtimePolicy::start(Box::new(ContextEcho));
        let mut last = 0.0;
        for _ in 0..200 {
            last = rt.tick(&[0.0; 36], &PolicyContext::default(), 1_000_000).expect("acts")[0];
            std::thread::sleep(Duration::from_micros(200));
        }
        assert!(rt.stop().is_some());
        assert!((100.0..=199.0).contains(&last), "the last action's tick {last}");
    }

    #[test]
    fn a_second_hand_over_restarts_the_clock_and_drops_the_action_in_flight() {
        // Virtual time, 1 kHz control, 250 Hz policy: an action is due 4 ms after its call.
        let mut w = PolicyWorker::start(Box::new(ContextEcho)).expect("worker starts");
        let mut r = VirtualPolicy::new(PolicyTiming::RateHz(250.0), 1e-3);
        r.reset();
        let deadline = Duration::from_secs(5);
        let mut at = |r: &mut VirtualPolicy, ms: u64| {
            r.tick(&mut w, deadline, ms as f64 * 1e-3, &[0.0; 36], &PolicyContext::default()).expect("acts")
                [1]
        };
        // First engagement from t = 1.000 s: the clock counts from there.
        let first: Vec<f64> = (1000..1010).map(|ms| at(&mut r, ms)).collect();
        assert_eq!(first[4], 0.0);
        assert!((first[8] - 0.004).abs() < 1e-6, "{first:?}");
        // The call made at 1.008 s is still in flight; the policy is taken on again at 3 s.
        r.hand_over();
        let again: Vec<f64> = (3000..3009).map(|ms| at(&mut r, ms)).collect();
        assert_eq!(&again[..4], &[0.0; 4], "nothing from the last engagement is used");
        assert_eq!(again[4], 0.0, "the clock starts again at the hand-over");
        assert!((again[8] - 0.004).abs() < 1e-6, "{again:?}");
    }

    #[test]
    fn at_the_control_rate_the_action_of_tick_k_is_used_in_tick_k() {
        let f = run(PolicyTiming::RateHz(1000.0), 5);
        assert_eq!(f, vec![1.0, 2.0, 3.0, 4.0, 5.0]);
    }

    #[test]
    fn below_the_control_rate_an_action_arrives_one_latency_later() {
        // 500 Hz: started at tick 0, delivered at tick 2; the next one starts at tick 2.
        let f = run(PolicyTiming::RateHz(500.0), 7);
        assert_eq!(f, vec![0.0, 0.0, 1.0, 1.0, 3.0, 3.0, 5.0]);
    }
}
