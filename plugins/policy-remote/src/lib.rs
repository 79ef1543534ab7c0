//! The paper's two-computer setup: inference on one computer, the 1 kHz control loop on
//! another, linked over UDP with the released code's protocol (4_model_remote_control.py).
//!
//! - Robot side: the `remote` policy backend ([`RemoteFactory`], [`RemotePolicy`]). Every
//!   control tick's 18 current values (F_ext, F_in, twist) go to the server as text
//!   `[v1, ..., v18]`; actions come back as 34-byte packets ([`codec`]). The server keeps its
//!   own history and pairs the latest observation with the 7th-latest, which is 6 ticks back
//!   only if every tick is sent once: the backend sends on each new control tick
//!   ([`PolicyContext::tick`]) and counts the ticks its thread missed.
//! - Server side: [`server::Server`], behind `tacdiff serve MODEL --listen H:P --reply H:P`.
//!
//! The backend runs in real time only ([`Policy::needs_real_time`]): a simulator's ticks do not
//! follow the wall clock the server's history and the network do.

#![warn(missing_docs)]

pub mod codec;
pub mod server;

use codec::{ACTION_PACKET_LEN, END, OBS_TEXT_MAX, PacketError, decode_action, encode_observation};
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::time::{Duration, Instant};
use tacdiff_core::observation::PolicyInput;
use tacdiff_core::params::{Param, ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::policy::{Policy, PolicyContext, PolicyFactory, PolicyOutput};
use thiserror::Error;

/// The released code's server port (observations go there).
pub const SERVER_PORT: u16 = 1501;
/// The released code's robot port (actions come back there).
pub const ROBOT_PORT: u16 = 2333;
/// How long a call with nothing to do (no new tick, no reply) sleeps before it returns. Much
/// shorter than a control tick, so the policy thread sees every tick's observation; long enough
/// that it sleeps instead of spinning a core. A sleep, not a socket timeout: Linux rounds
/// `SO_RCVTIMEO` up to whole jiffies (1 to 4 ms), which made the thread miss most ticks
/// (measured: 108 of 600 ticks sent).
const POLL: Duration = Duration::from_micros(100);
/// Observations the server must hold before it answers (the latest and the 7th-latest).
pub const HISTORY: usize = 7;

/// Errors of the remote link.
#[derive(Debug, Error)]
pub enum RemoteError {
    /// An address parameter that does not name one host:port.
    #[error("{field} `{value}`: {reason}")]
    Address {
        /// The parameter (or option).
        field: &'static str,
        /// What was given.
        value: String,
        /// Why it is unusable.
        reason: String,
    },
    /// The socket could not be bound or set up.
    #[error("{field} {addr}: {source}")]
    Socket {
        /// The parameter (or option) naming the address.
        field: &'static str,
        /// The address.
        addr: SocketAddr,
        /// The system's reason.
        source: std::io::Error,
    },
    /// An observation that the protocol cannot carry.
    #[error("observation: {0}")]
    Observation(#[from] PacketError),
    /// No action, or none recent enough.
    #[error("{0}")]
    Stale(String),
    /// The server's policy failed.
    #[error("policy: {0}")]
    Policy(PluginError),
}

impl From<RemoteError> for PluginError {
    fn from(e: RemoteError) -> Self {
        match e {
            RemoteError::Address { .. } | RemoteError::Socket { .. } => PluginError::Params(e.to_string()),
            _ => PluginError::from_cause(e),
        }
    }
}

/// Resolves `host:port` (a name or an address) to its first socket address.
pub fn resolve(field: &'static str, value: &str) -> Result<SocketAddr, RemoteError> {
    let bad = |reason: String| RemoteError::Address { field, value: value.to_string(), reason };
    let v = value.trim();
    if v.is_empty() {
        return Err(bad("an address host:port is required".into()));
    }
    let mut addrs = v.to_socket_addrs().map_err(|e| bad(format!("not a host:port ({e})")))?;
    addrs.next().ok_or_else(|| bad("resolves to no address".into()))
}

/// Settings of the robot side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RemoteConfig {
    /// The server (observations go there).
    pub send_to: SocketAddr,
    /// Where this side listens for actions (its port is the server's reply port).
    pub listen_on: SocketAddr,
    /// The oldest action the policy hands on; older (or none this long after the trial's
    /// first observation) ends the trial.
    pub max_age: Duration,
}

/// Counters of one trial on the robot side.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RemoteStats {
    /// Observations sent.
    pub sent: u64,
    /// Observations that could not be sent (the system refused the datagram).
    pub send_errors: u64,
    /// Control ticks whose observation the policy thread never saw (the server's pairing is
    /// off by that many ticks for the next 6).
    pub skipped_ticks: u64,
    /// Actions taken.
    pub received: u64,
    /// Packets dropped as malformed.
    pub bad_packets: u64,
    /// Packets dropped because they came from another host than the server.
    pub foreign_packets: u64,
    /// Well-formed actions dropped because they arrived before this trial had sent the 7
    /// observations the server needs (left over from the previous trial).
    pub early_packets: u64,
    /// Seconds from the trial's first observation to now (or to the trial's end).
    pub elapsed_s: f64,
    /// The oldest an action got before the next one arrived [s].
    pub max_gap_s: f64,
}

impl RemoteStats {
    /// Actions received per second of the trial.
    pub fn actions_per_s(&self) -> f64 {
        if self.elapsed_s > 0.0 { self.received as f64 / self.elapsed_s } else { 0.0 }
    }
}

/// The robot side of the link.
pub struct RemotePolicy {
    config: RemoteConfig,
    socket: UdpSocket,
    tx: [u8; OBS_TEXT_MAX],
    /// One byte longer than a packet, so an oversized datagram shows as too long.
    rx: [u8; ACTION_PACKET_LEN + 1],
    latest: PolicyOutput,
    last_tick: Option<u64>,
    first_sent: Option<Instant>,
    last_action: Option<Instant>,
    stats: RemoteStats,
}

impl RemotePolicy {
    /// Binds `listen_on` and sends to `send_to`.
    pub fn new(config: RemoteConfig) -> Result<Self, RemoteError> {
        let err = |source| RemoteError::Socket { field: "listen_on", addr: config.listen_on, source };
        let socket = UdpSocket::bind(config.listen_on).map_err(err)?;
        socket.set_nonblocking(true).map_err(err)?;
        Ok(Self {
            config,
            socket,
            tx: [0; OBS_TEXT_MAX],
            rx: [0; ACTION_PACKET_LEN + 1],
            latest: [0.0; 6],
            last_tick: None,
            first_sent: None,
            last_action: None,
            stats: RemoteStats::default(),
        })
    }

    /// The address actions are received on (the bound port, when `listen_on` asked for port 0).
    pub fn local_addr(&self) -> Option<SocketAddr> {
        self.socket.local_addr().ok()
    }

    /// The counters of the current trial.
    pub fn stats(&self) -> RemoteStats {
        let mut s = self.stats;
        s.elapsed_s = self.first_sent.map_or(0.0, |t| t.elapsed().as_secs_f64());
        s
    }

    /// Takes every queued reply (at most 64, so a flooding sender cannot hold the thread) and
    /// returns how many datagrams were read.
    fn receive(&mut self) -> usize {
        let mut read = 0;
        while read < 64 {
            match self.socket.recv_from(&mut self.rx) {
                Ok((n, from)) => {
                    read += 1;
                    if from.ip() != self.config.send_to.ip() {
                        self.stats.foreign_packets += 1;
                        continue;
                    }
                    match decode_action(&self.rx[..n]) {
                        Ok(_) if self.stats.sent < HISTORY as u64 => self.stats.early_packets += 1,
                        Ok((_, a)) => {
                            let now = Instant::now();
                            if let Some(t) = self.last_action {
                                self.stats.max_gap_s = self.stats.max_gap_s.max((now - t).as_secs_f64());
                            }
                            self.latest = a;
                            self.last_action = Some(now);
                            self.stats.received += 1;
                        }
                        Err(_) => self.stats.bad_packets += 1,
                    }
                }
                // Nothing queued (WouldBlock), or Linux reporting an earlier datagram's ICMP
                // error (port unreachable: the server is not up yet); the staleness limit
                // decides when that ends the trial.
                Err(_) => break,
            }
        }
        read
    }

    fn log_trial(&self) {
        if self.first_sent.is_none() {
            return;
        }
        let s = self.stats();
        tracing::info!(
            "remote {}: {} observations sent, {} actions received ({:.1}/s), longest gap {:.1} ms, {} ticks missed, {} bad, {} foreign, {} early packets, {} send errors",
            self.config.send_to,
            s.sent,
            s.received,
            s.actions_per_s(),
            s.max_gap_s * 1e3,
            s.skipped_ticks,
            s.bad_packets,
            s.foreign_packets,
            s.early_packets,
            s.send_errors
        );
    }

    /// One call of the policy thread: sends the tick's observation if it is new, takes the
    /// replies, and hands on the latest action (zero until the first) unless it is too old.
    pub fn step(&mut self, input: &PolicyInput, tick: u64) -> Result<PolicyOutput, RemoteError> {
        let new_tick = self.last_tick != Some(tick);
        if new_tick {
            if let Some(last) = self.last_tick
                && tick > last + 1
            {
                self.stats.skipped_ticks += tick - last - 1;
            }
            self.last_tick = Some(tick);
            let n = encode_observation(&input[..codec::OBS_VALUES], &mut self.tx)?;
            match self.socket.send_to(&self.tx[..n], self.config.send_to) {
                Ok(_) => self.stats.sent += 1,
                Err(_) => self.stats.send_errors += 1,
            }
            self.first_sent.get_or_insert_with(Instant::now);
        }
        if self.receive() == 0 && !new_tick {
            std::thread::sleep(POLL);
        }
        let max = self.config.max_age;
        match (self.last_action, self.first_sent) {
            (Some(t), _) if t.elapsed() > max => Err(RemoteError::Stale(format!(
                "remote: the latest action from {} is {:.3} s old (max_age_s = {})",
                self.config.send_to,
                t.elapsed().as_secs_f64(),
                max.as_secs_f64()
            ))),
            (None, Some(t)) if t.elapsed() > max => Err(RemoteError::Stale(format!(
                "remote: no action from {} within {:.3} s of the first observation (max_age_s = {}); \
                 is a server (`tacdiff serve`) running there and replying to port {}?",
                self.config.send_to,
                t.elapsed().as_secs_f64(),
                max.as_secs_f64(),
                self.local_addr().map_or(self.config.listen_on.port(), |a| a.port())
            ))),
            _ => Ok(self.latest),
        }
    }
}

impl Policy for RemotePolicy {
    /// New trial: the server's history is emptied (`end`), replies still queued are dropped,
    /// and the counters restart. The seed cannot travel over the protocol: the server's
    /// sampling noise is its own.
    fn reset(&mut self, _seed: u64) {
        self.log_trial();
        let _ = self.socket.send_to(END, self.config.send_to);
        // Drop what is queued (a server that keeps sending is cut off after 20 ms).
        let t0 = Instant::now();
        while self.socket.recv_from(&mut self.rx).is_ok() && t0.elapsed() < Duration::from_millis(20) {}
        self.latest = [0.0; 6];
        self.last_tick = None;
        self.first_sent = None;
        self.last_action = None;
        self.stats = RemoteStats::default();
    }

    fn act(&mut self, input: &PolicyInput) -> Result<PolicyOutput, PluginError> {
        // Without a tick number every call is a new observation.
        let tick = self.last_tick.map_or(0, |t| t + 1);
        Ok(self.step(input, tick)?)
    }

    fn act_at(&mut self, input: &PolicyInput, context: &PolicyContext) -> Result<PolicyOutput, PluginError> {
        Ok(self.step(input, context.tick)?)
    }

    fn needs_real_time(&self) -> bool {
        true
    }
}

impl Drop for RemotePolicy {
    fn drop(&mut self) {
        self.log_trial();
    }
}

const SEND_TO: Param<str> = Param::text(
    "send_to",
    Some("127.0.0.1:1501"),
    "The inference server, host:port (the released code's server port is 1501): each control tick's 18 current values go there as text.",
);
const LISTEN_ON: Param<str> = Param::text(
    "listen_on",
    Some("0.0.0.0:2333"),
    "Where actions come back, host:port (the released code's robot port is 2333; the server's --reply).",
);
const MAX_AGE: Param<f64> = Param::scalar(
    "max_age_s",
    "s",
    0.1,
    0.002,
    10.0,
    "Staleness limit: an action older than this, or none this long after the trial's first observation, ends the trial.",
);

/// Parameters of the `remote` backend.
pub const PARAMS: &[ParamSpec] = &[SEND_TO.spec(), LISTEN_ON.spec(), MAX_AGE.spec()];

/// The `remote` backend.
#[derive(Clone, Copy, Debug, Default)]
pub struct RemoteFactory;

impl PolicyFactory for RemoteFactory {
    fn name(&self) -> &str {
        "remote"
    }
    fn description(&self) -> &str {
        "the released code's UDP link to an inference server (`tacdiff serve`): observations out, actions back; real time only"
    }
    fn params(&self) -> &[ParamSpec] {
        PARAMS
    }
    fn create(&self, params: &Params) -> Result<Box<dyn Policy>, PluginError> {
        let max_age_s = params.get(MAX_AGE);
        if !(max_age_s.is_finite() && max_age_s > 0.0) {
            return Err(PluginError::Params(format!(
                "max_age_s = {max_age_s} (a positive number of seconds)"
            )));
        }
        let config = RemoteConfig {
            send_to: resolve("send_to", params.get(SEND_TO))?,
            listen_on: resolve("listen_on", params.get(LISTEN_ON))?,
            max_age: Duration::from_secs_f64(max_age_s),
        };
        Ok(Box::new(RemotePolicy::new(config)?))
    }
}
