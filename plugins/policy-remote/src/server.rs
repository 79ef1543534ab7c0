//! The server side of the link (`tacdiff serve`): observations in, actions out, any backend.
//!
//! Like the released server it keeps its own history and builds the model input from the
//! latest observation and the 7th-latest (6 ticks back when the robot sends every tick), and
//! `end` empties it. Unlike it, it infers once per batch of new observations instead of
//! repeating on an unchanged history: an action on the same inputs adds nothing the robot can
//! use, and one action per new input makes the served sequence reproducible for a seed.

use crate::codec::{Datagram, OBS_VALUES, decode_observation, encode_action};
use crate::{HISTORY, RemoteError};
use std::io::ErrorKind;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use tacdiff_core::observation::PolicyInput;
use tacdiff_core::policy::Policy;

/// How long the server blocks waiting for a datagram before it checks for a stop.
const WAIT: Duration = Duration::from_millis(50);

/// Counters of a serving run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ServeStats {
    /// Observations taken.
    pub observations: u64,
    /// Datagrams dropped as malformed.
    pub bad_packets: u64,
    /// `end` datagrams (history emptied).
    pub ends: u64,
    /// Actions sent.
    pub served: u64,
    /// Actions the system refused to send.
    pub send_errors: u64,
    /// Actions not sent because they were not finite.
    pub non_finite: u64,
    /// Seconds since the run started.
    pub elapsed_s: f64,
}

impl ServeStats {
    /// Actions served per second of the run.
    pub fn actions_per_s(&self) -> f64 {
        if self.elapsed_s > 0.0 { self.served as f64 / self.elapsed_s } else { 0.0 }
    }
}

/// The last [`HISTORY`] observations, oldest overwritten.
#[derive(Debug, Default)]
struct History {
    ring: [[f32; OBS_VALUES]; HISTORY],
    /// Observations pushed since the last clear.
    len: usize,
}

impl History {
    fn push(&mut self, o: [f32; OBS_VALUES]) {
        self.ring[self.len % HISTORY] = o;
        self.len += 1;
    }

    /// The latest observation, then the 7th-latest: the model's 36 inputs.
    fn input(&self) -> Option<PolicyInput> {
        if self.len < HISTORY {
            return None;
        }
        let latest = &self.ring[(self.len - 1) % HISTORY];
        let oldest = &self.ring[(self.len - HISTORY) % HISTORY];
        let mut x = [0f32; 36];
        x[..OBS_VALUES].copy_from_slice(latest);
        x[OBS_VALUES..].copy_from_slice(oldest);
        Some(x)
    }
}

/// A bound server.
pub struct Server {
    socket: UdpSocket,
    listen: SocketAddr,
}

impl Server {
    /// Binds `listen` (the robot's `send_to`).
    pub fn bind(listen: SocketAddr) -> Result<Self, RemoteError> {
        let err = |source| RemoteError::Socket { field: "--listen", addr: listen, source };
        let socket = UdpSocket::bind(listen).map_err(err)?;
        socket.set_read_timeout(Some(WAIT)).map_err(err)?;
        Ok(Self { socket, listen })
    }

    /// The bound address (the port, when `listen` asked for port 0).
    pub fn local_addr(&self) -> Option<SocketAddr> {
        self.socket.local_addr().ok()
    }

    /// Serves until `stop` is set: each batch of new observations gives one action from
    /// `policy`, sent to `reply` (the robot's `listen_on`). `report` is called about once a
    /// second with the counters so far. A policy error ends the run.
    pub fn run(
        &mut self,
        reply: SocketAddr,
        policy: &mut dyn Policy,
        stop: &AtomicBool,
        mut report: impl FnMut(&ServeStats),
    ) -> Result<ServeStats, RemoteError> {
        let start = Instant::now();
        let mut next_report = start + Duration::from_secs(1);
        let mut stats = ServeStats::default();
        let mut history = History::default();
        let mut fresh = false;
        let mut buf = [0u8; 2048];
        let io = |e| RemoteError::Socket { field: "--listen", addr: self.listen, source: e };
        while !stop.load(Ordering::Relaxed) {
            // Block for the first datagram, then take all that are queued, so the action is
            // computed on the newest observation.
            self.socket.set_nonblocking(false).map_err(io)?;
            let mut blocking = true;
            loop {
                match self.socket.recv_from(&mut buf) {
                    Ok((n, _)) => match decode_observation(&buf[..n]) {
                        Ok(Datagram::Observation(o)) => {
                            history.push(o);
                            stats.observations += 1;
                            fresh = true;
                        }
                        Ok(Datagram::End) => {
                            history = History::default();
                            stats.ends += 1;
                            fresh = false;
                        }
                        Err(e) => {
                            stats.bad_packets += 1;
                            tracing::debug!("dropped a datagram: {e}");
                        }
                    },
                    Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => break,
                    // An ICMP error of an earlier reply (the robot's port is closed): not ours
                    // to end the run over.
                    Err(_) => break,
                }
                if blocking {
                    self.socket.set_nonblocking(true).map_err(io)?;
                    blocking = false;
                }
            }
            if fresh && let Some(x) = history.input() {
                fresh = false;
                let a = policy.act(&x).map_err(RemoteError::Policy)?;
                if a.iter().all(|v| v.is_finite()) {
                    let packet = encode_action(stats.served as u8, &a);
                    match self.socket.send_to(&packet, reply) {
                        Ok(_) => stats.served += 1,
                        Err(_) => stats.send_errors += 1,
                    }
                } else {
                    stats.non_finite += 1;
                }
            }
            if Instant::now() >= next_report {
                next_report += Duration::from_secs(1);
                stats.elapsed_s = start.elapsed().as_secs_f64();
                report(&stats);
            }
        }
        stats.elapsed_s = start.elapsed().as_secs_f64();
        Ok(stats)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_input_pairs_the_latest_with_the_seventh_latest() {
        let mut h = History::default();
        for k in 0..6 {
            h.push([k as f32; OBS_VALUES]);
            assert!(h.input().is_none(), "{} observations are not enough", k + 1);
        }
        for k in 6..20 {
            h.push([k as f32; OBS_VALUES]);
            let x = h.input().expect("7 or more");
            assert_eq!((x[0], x[17], x[18], x[35]), (k as f32, k as f32, (k - 6) as f32, (k - 6) as f32));
        }
    }
}
