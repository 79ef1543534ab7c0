//! The robot side (`remote`) against the server side (`tacdiff serve`'s loop) over loopback,
//! with a real model: the actions that come back are the ones the backend gives locally.

use std::net::{SocketAddr, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use tacdiff_core::policy::{Policy, PolicyContext};
use tacdiff_diffusion_model::{Model, ModelConfig};
use tacdiff_policy_native::{NativeOptions, NativePolicy};
use tacdiff_policy_remote::codec::encode_action;
use tacdiff_policy_remote::server::Server;
use tacdiff_policy_remote::{RemoteConfig, RemotePolicy};

fn loopback() -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], 0))
}

/// Observation k: 18 values that differ in every tick and component.
fn observation(k: usize) -> [f32; 18] {
    std::array::from_fn(|i| ((k * 18 + i) as f32 * 0.37).sin() * (1.0 + i as f32))
}

fn client(send_to: SocketAddr, max_age: Duration) -> RemotePolicy {
    RemotePolicy::new(RemoteConfig { send_to, listen_on: loopback(), max_age }).expect("client binds")
}

#[test]
fn remote_against_serve_returns_the_local_backends_actions() {
    const SEED: u64 = 11;
    const ACTIONS: usize = 40;
    let model = Model::random(&ModelConfig::df(1).expect("df1"), 5).expect("model");
    let native = |seed| NativePolicy::from_model(&model, NativeOptions { seed, ..NativeOptions::default() });
    let mut served = native(SEED).expect("server policy");
    let mut local = native(SEED).expect("local policy");

    let mut server = Server::bind(loopback()).expect("server binds");
    let server_addr = server.local_addr().expect("server address");
    let mut remote = client(server_addr, Duration::from_secs(30));
    remote.reset(0);
    let reply = remote.local_addr().expect("client address");
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let handle = std::thread::spawn(move || server.run(reply, &mut served, &s, |_| {}));

    // Lockstep: tick k sends observation k; from the 7th on, wait for the action it yields.
    let obs: Vec<[f32; 18]> = (0..ACTIONS + 6).map(observation).collect();
    let mut got = Vec::new();
    let t0 = Instant::now();
    for (k, o) in obs.iter().enumerate() {
        let mut input = [0f32; 36];
        input[..18].copy_from_slice(o);
        let ctx = PolicyContext { tick: k as u64, ..PolicyContext::default() };
        let mut a = remote.act_at(&input, &ctx).expect("fresh");
        if k >= 6 {
            let want = (k - 5) as u64;
            let wait = Instant::now();
            while remote.stats().received < want {
                assert!(
                    wait.elapsed() < Duration::from_secs(20),
                    "no action for tick {k}: {:?}",
                    remote.stats()
                );
                a = remote.act_at(&input, &ctx).expect("fresh");
            }
            got.push(a);
        }
    }
    let secs = t0.elapsed().as_secs_f64();
    stop.store(true, Ordering::Relaxed);
    let stats = handle.join().expect("server thread").expect("server ran");

    let mut want = Vec::new();
    let t1 = Instant::now();
    for k in 6..obs.len() {
        let mut x = [0f32; 36];
        x[..18].copy_from_slice(&obs[k]);
        x[18..].copy_from_slice(&obs[k - 6]);
        want.push(local.act(&x).expect("local action"));
    }
    let local_secs = t1.elapsed().as_secs_f64();
    assert_eq!(got, want, "the served actions are the local backend's, bit for bit");
    let r = remote.stats();
    assert_eq!(
        (r.sent, r.received, r.bad_packets, r.skipped_ticks),
        (obs.len() as u64, ACTIONS as u64, 0, 0)
    );
    assert_eq!(
        (stats.observations, stats.served, stats.bad_packets, stats.ends),
        (obs.len() as u64, ACTIONS as u64, 0, 1)
    );
    println!(
        "remote/serve round trip, native DF1 (random weights, 58 network calls): {ACTIONS} actions in {secs:.3} s = {:.1} actions/s (lockstep, one observation per action); the same backend locally: {:.1} actions/s",
        ACTIONS as f64 / secs,
        ACTIONS as f64 / local_secs
    );
}

#[test]
fn bad_and_foreign_packets_are_counted_and_dropped() {
    // A stand-in server on loopback: the client takes packets from its host only.
    let server = UdpSocket::bind(loopback()).expect("bind");
    let mut remote = client(server.local_addr().expect("addr"), Duration::from_secs(30));
    let to = remote.local_addr().expect("client address");
    let input = [0.5f32; 36];
    for k in 0..7 {
        remote.act_at(&input, &PolicyContext { tick: k, ..PolicyContext::default() }).expect("fresh");
    }
    let good = encode_action(3, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    let mut bad_header = good;
    bad_header[0] = 0;
    let mut nan = good;
    nan[6..10].copy_from_slice(&f32::NAN.to_le_bytes());
    for p in [&good[..20], &bad_header[..], &nan[..], &[good.as_slice(), &[1]].concat()[..], b"[1, 2, 3]"] {
        server.send_to(p, to).expect("send");
    }
    // 127.0.0.2 is loopback too, but not the server's host: a well-formed action from it is
    // refused.
    let stranger = UdpSocket::bind(SocketAddr::from(([127, 0, 0, 2], 0))).expect("bind 127.0.0.2");
    stranger.send_to(&encode_action(0, &[7.0; 6]), to).expect("send");
    server.send_to(&good, to).expect("send");
    let ctx = PolicyContext { tick: 6, ..PolicyContext::default() };
    let t0 = Instant::now();
    let mut a = [0f32; 6];
    let seen = |s: tacdiff_policy_remote::RemoteStats| s.received + s.bad_packets + s.foreign_packets;
    while seen(remote.stats()) < 7 && t0.elapsed() < Duration::from_secs(10) {
        a = remote.act_at(&input, &ctx).expect("fresh");
    }
    let s = remote.stats();
    assert_eq!((s.received, s.bad_packets, s.foreign_packets, s.sent), (1, 5, 1, 7));
    assert_eq!(a, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
}

#[test]
fn actions_left_over_from_the_last_trial_are_not_taken() {
    let server = UdpSocket::bind(loopback()).expect("bind");
    let mut remote = client(server.local_addr().expect("addr"), Duration::from_secs(30));
    let to = remote.local_addr().expect("client address");
    // Before the trial's 7th observation the server cannot have answered it.
    server.send_to(&encode_action(0, &[9.0; 6]), to).expect("send");
    let input = [0.5f32; 36];
    let t0 = Instant::now();
    while remote.stats().early_packets == 0 && t0.elapsed() < Duration::from_secs(10) {
        let a = remote.act_at(&input, &PolicyContext::default()).expect("fresh");
        assert_eq!(a, [0.0; 6]);
    }
    assert_eq!((remote.stats().early_packets, remote.stats().received), (1, 0));
}

#[test]
fn no_server_ends_the_trial_at_the_staleness_limit() {
    // A bound socket that never answers.
    let silent = UdpSocket::bind(loopback()).expect("bind");
    let mut remote = client(silent.local_addr().expect("addr"), Duration::from_millis(30));
    let input = [0.0f32; 36];
    let t0 = Instant::now();
    let mut tick = 0;
    let err = loop {
        match remote.act_at(&input, &PolicyContext { tick, ..PolicyContext::default() }) {
            Ok(a) => assert_eq!(a, [0.0; 6], "zero until the first action"),
            Err(e) => break e.to_string(),
        }
        tick += 1;
        assert!(t0.elapsed() < Duration::from_secs(10), "the limit never tripped");
    };
    assert!(t0.elapsed() >= Duration::from_millis(30));
    assert!(err.contains("max_age_s = 0.03") && err.contains("no action"), "{err}");
}

#[test]
fn missed_ticks_are_counted_and_repeated_ticks_not_resent() {
    let silent = UdpSocket::bind(loopback()).expect("bind");
    let mut remote = client(silent.local_addr().expect("addr"), Duration::from_secs(30));
    let input = [0.0f32; 36];
    for tick in [0, 0, 0, 1, 4, 4, 5] {
        remote.act_at(&input, &PolicyContext { tick, ..PolicyContext::default() }).expect("fresh");
    }
    let s = remote.stats();
    assert_eq!((s.sent, s.skipped_ticks), (4, 2));
    assert!(remote.needs_real_time());
}

#[test]
fn through_the_real_time_runner_each_control_tick_is_sent_once() {
    use tacdiff_core::executor::RealtimePolicy;
    const TICKS: u64 = 600;
    let model = Model::random(&ModelConfig::df(1).expect("df1"), 5).expect("model");
    let mut served = NativePolicy::from_model(&model, NativeOptions::default()).expect("server policy");
    let mut server = Server::bind(loopback()).expect("server binds");
    let mut remote = client(server.local_addr().expect("server address"), Duration::from_secs(5));
    remote.reset(0);
    let reply = remote.local_addr().expect("client address");
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let handle = std::thread::spawn(move || server.run(reply, &mut served, &s, |_| {}));

    // The control loop's side: publish one observation per 1 ms tick, read the latest action.
    let mut rt = RealtimePolicy::start(Box::new(remote));
    let t0 = Instant::now();
    let mut nonzero = 0;
    for k in 0..TICKS {
        let mut input = [0f32; 36];
        input[..18].copy_from_slice(&observation(k as usize));
        let a = rt.tick(&input, &PolicyContext::default(), 5000).expect("the runner hands on actions");
        if a.iter().any(|v| *v != 0.0) {
            nonzero += 1;
        }
        let next = t0 + Duration::from_millis(k + 1);
        std::thread::sleep(next.saturating_duration_since(Instant::now()));
    }
    let secs = t0.elapsed().as_secs_f64();
    assert!(rt.stop().is_some(), "the policy thread stops");
    stop.store(true, Ordering::Relaxed);
    let stats = handle.join().expect("server thread").expect("server ran");
    // Never more observations than ticks (a tick sent twice would shift the server's pairing);
    // a loaded machine may make the policy thread miss a few (a socket timeout in place of the
    // sleep, rounded up to jiffies, sent 108 of 600).
    assert!(stats.observations <= TICKS, "{stats:?}");
    assert!(stats.observations >= TICKS / 2, "{stats:?}");
    assert!(stats.served > 0 && nonzero > 0, "{stats:?}");
    println!(
        "real-time runner at 1 kHz for {secs:.2} s: {} of {TICKS} ticks sent, {} actions served ({:.1}/s)",
        stats.observations,
        stats.served,
        stats.served as f64 / secs
    );
}
