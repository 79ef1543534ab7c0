//! Safety: Cartesian limits and reflexes checked on every tick whatever produced the command,
//! the defined stop, watchdogs, and fault injection for testing them.
//!
//! A trip is handled one way: the executor stops, ramping the feed-forward to zero over
//! `stop_ramp_s` while holding the pose where the trip happened with the hold stiffness, then
//! ends the trial with the named reason ([`Violation`] or [`Fault`]). The commanded wrench is
//! clamped to the limits on every tick, the tick of the trip included.

pub mod inject;
mod limits;
mod monitor;
mod violation;

pub use limits::{
    DEFAULT_CONTACT_FORCE_N, DEFAULT_CONTACT_TORQUE_NM, DEFAULT_FEED_FORWARD, DEFAULT_WRENCH, LimitError,
    SafetyLimits,
};
pub use monitor::{Monitor, Peaks, Trip};
pub use violation::{AXES, Fault, Limit, Source, Violation};
