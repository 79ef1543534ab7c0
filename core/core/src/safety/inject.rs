//! Fault injection from task files (`faults:`), for testing the safety layer end to end.
//!
//! Each fault wraps a real plugin and makes it misbehave from a trial time on: the wrapper only
//! does the bad thing. What ends the trial, and the name in its report, comes from what the
//! executor observed, never from the injector.
//!
//! ```yaml
//! faults:
//!   - {kind: filter_nan, at_s: 2.0}
//!   - {kind: ft_spike, at_s: 1.5, duration_s: 0.005, wrench: [0, 0, 400, 0, 0, 0]}
//! ```

use crate::driver::{DriverError, DriverInfo, RobotDriver, TrialSetup};
use crate::error::PluginError;
use crate::filter::Filter;
use crate::observation::PolicyInput;
use crate::policy::{Policy, PolicyContext, PolicyOutput};
use crate::robot::{RobotModel, RobotState};
use crate::spatial::{JointVector, Wrench};
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// What goes wrong.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// The policy returns NaN actions.
    PolicyNan,
    /// The policy's `act` blocks and never returns.
    PolicyStall,
    /// The policy takes `factor` times as long per action.
    PolicySlow,
    /// The force/torque reading jumps by `wrench` for `duration_s`.
    FtSpike,
    /// The driver reports an error when the next command is sent.
    DriverError,
    /// The robot ends the motion with a reflex when the next command is sent (what a real
    /// robot's driver reports as `DriverError::Robot`).
    RobotReflex,
    /// The filter returns NaN.
    FilterNan,
}

/// One injected fault.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    /// What goes wrong.
    pub kind: FaultKind,
    /// Trial time it starts [s].
    #[serde(default)]
    pub at_s: f64,
    /// How long it lasts [s] (`ft_spike`; default: one tick).
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// Added to the measured external wrench, TCP frame [N x3, Nm x3] (`ft_spike`).
    #[serde(default)]
    pub wrench: Option<[f64; 6]>,
    /// Slow-down factor (`policy_slow`, default 10).
    #[serde(default)]
    pub factor: Option<f64>,
}

impl FaultSpec {
    /// What is wrong with this fault's fields, if anything.
    pub fn problem(&self) -> Option<String> {
        if !(self.at_s.is_finite() && self.at_s >= 0.0) {
            return Some(format!("at_s must be a finite time >= 0 s, got {}", self.at_s));
        }
        if let Some(d) = self.duration_s
            && !(d.is_finite() && d > 0.0 && d <= 600.0)
        {
            return Some(format!("duration_s must be in (0, 600] s, got {d}"));
        }
        if let Some(f) = self.factor
            && !(f.is_finite() && (1.0..=1000.0).contains(&f))
        {
            return Some(format!("factor must be in [1, 1000], got {f}"));
        }
        if let Some(w) = self.wrench
            && w.iter().any(|x| !x.is_finite())
        {
            return Some("wrench must be six finite values [N x3, Nm x3]".into());
        }
        if self.kind == FaultKind::FtSpike && self.wrench.is_none() {
            return Some("ft_spike needs a wrench [N x3, Nm x3]".into());
        }
        None
    }
}

/// Trial time shared by the wrappers: ticks the driver has been sent, and the period.
#[derive(Clone)]
struct Clock {
    ticks: Arc<AtomicU64>,
    period_s: f64,
}

impl Clock {
    fn now_s(&self) -> f64 {
        self.ticks.load(Ordering::Relaxed) as f64 * self.period_s
    }
}

fn active(faults: &[FaultSpec], kind: FaultKind, now_s: f64, period_s: f64) -> Option<&FaultSpec> {
    faults.iter().find(|f| {
        f.kind == kind
            && now_s + 1e-9 >= f.at_s
            && f.duration_s.is_none_or(|d| now_s < f.at_s + d.max(period_s))
    })
}

/// The plugins one executor drives.
pub struct Plugins {
    /// The robot.
    pub driver: Box<dyn RobotDriver>,
    /// The feed-forward filter.
    pub filter: Box<dyn Filter>,
    /// The policy, if the task names one.
    pub policy: Option<Box<dyn Policy>>,
}

/// Wraps the plugins of one executor with the task's faults (a no-op without faults).
pub fn inject(faults: &[FaultSpec], plugins: Plugins) -> Plugins {
    if faults.is_empty() {
        return plugins;
    }
    let Plugins { driver, filter, policy } = plugins;
    let clock = Clock { ticks: Arc::new(AtomicU64::new(0)), period_s: driver.info().period_s };
    let faults: Arc<[FaultSpec]> = faults.into();
    let driver = Box::new(FaultyDriver { inner: driver, faults: faults.clone(), clock: clock.clone() });
    let filter = Box::new(FaultyFilter { inner: filter, faults: faults.clone(), clock: clock.clone() });
    let policy = policy.map(|p| Box::new(FaultyPolicy { inner: p, faults, clock }) as Box<dyn Policy>);
    Plugins { driver, filter, policy }
}

struct FaultyDriver {
    inner: Box<dyn RobotDriver>,
    faults: Arc<[FaultSpec]>,
    clock: Clock,
}

impl RobotDriver for FaultyDriver {
    fn info(&self) -> &DriverInfo {
        self.inner.info()
    }
    fn start_trial(&mut self, seed: u64) -> Result<TrialSetup, DriverError> {
        self.clock.ticks.store(0, Ordering::Relaxed);
        self.inner.start_trial(seed)
    }
    fn read(&mut self, state: &mut RobotState, model: &mut RobotModel) -> Result<(), DriverError> {
        self.inner.read(state, model)?;
        let now = self.clock.now_s();
        if let Some(f) = active(&self.faults, FaultKind::FtSpike, now, self.clock.period_s)
            && let Some(w) = f.wrench
        {
            state.external_wrench += Wrench::from_column_slice(&w);
        }
        Ok(())
    }
    fn write(&mut self, tau: &JointVector) -> Result<(), DriverError> {
        let now = self.clock.now_s();
        if active(&self.faults, FaultKind::DriverError, now, self.clock.period_s).is_some() {
            // What a robot link says when it drops: the executor must cope with the error.
            return Err(DriverError::Fault("communication with the robot lost".into()));
        }
        if active(&self.faults, FaultKind::RobotReflex, now, self.clock.period_s).is_some() {
            // The robot's own stop, named as libfranka names a reflex.
            return Err(DriverError::Robot(
                "libfranka: Move command aborted: motion aborted by reflex! [\"cartesian_reflex\"] (injected)".into(),
            ));
        }
        self.inner.write(tau)?;
        self.clock.ticks.fetch_add(1, Ordering::Relaxed);
        Ok(())
    }
    fn finish_trial(&mut self) {
        self.inner.finish_trial();
    }
    fn applied_torque(&self) -> Option<JointVector> {
        self.inner.applied_torque()
    }
    fn link_report(&self) -> Option<crate::driver::LinkReport> {
        self.inner.link_report()
    }
    fn recent_states_csv(&self) -> Option<String> {
        self.inner.recent_states_csv()
    }
    fn watch_stop(&mut self, stop: &crate::stop::StopRequest) {
        self.inner.watch_stop(stop);
    }
    fn held_part_pose(&self) -> Option<crate::spatial::Pose> {
        self.inner.held_part_pose()
    }
}

struct FaultyFilter {
    inner: Box<dyn Filter>,
    faults: Arc<[FaultSpec]>,
    clock: Clock,
}

impl Filter for FaultyFilter {
    fn reset(&mut self, initial: &Wrench) {
        self.inner.reset(initial);
    }
    fn step(&mut self, target: &Wrench) -> Result<Wrench, PluginError> {
        let out = self.inner.step(target)?;
        let now = self.clock.now_s();
        Ok(if active(&self.faults, FaultKind::FilterNan, now, self.clock.period_s).is_some() {
            Wrench::repeat(f64::NAN)
        } else {
            out
        })
    }
}

struct FaultyPolicy {
    inner: Box<dyn Policy>,
    faults: Arc<[FaultSpec]>,
    clock: Clock,
}

impl FaultyPolicy {
    /// `call` on the inner policy, with the faults active now applied around it.
    fn faulty(
        &mut self,
        call: impl FnOnce(&mut dyn Policy) -> Result<PolicyOutput, PluginError>,
    ) -> Result<PolicyOutput, PluginError> {
        let now = self.clock.now_s();
        let p = self.clock.period_s;
        if active(&self.faults, FaultKind::PolicyStall, now, p).is_some() {
            loop {
                std::thread::sleep(Duration::from_secs(3600));
            }
        }
        let t0 = Instant::now();
        let a = call(self.inner.as_mut())?;
        if let Some(f) = active(&self.faults, FaultKind::PolicySlow, now, p) {
            let extra = t0.elapsed().mul_f64(f.factor.unwrap_or(10.0) - 1.0);
            std::thread::sleep(extra);
        }
        if active(&self.faults, FaultKind::PolicyNan, now, p).is_some() {
            return Ok([f32::NAN; 6]);
        }
        Ok(a)
    }
}

impl Policy for FaultyPolicy {
    fn reset(&mut self, seed: u64) {
        self.inner.reset(seed);
    }
    fn act(&mut self, input: &PolicyInput) -> Result<PolicyOutput, PluginError> {
        self.faulty(|p| p.act(input))
    }
    fn act_at(&mut self, input: &PolicyInput, context: &PolicyContext) -> Result<PolicyOutput, PluginError> {
        self.faulty(|p| p.act_at(input, context))
    }
}
