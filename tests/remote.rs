//! `tacdiff serve` as a process, the `remote` backend against it over loopback with a shipped
//! model; and the executor refusing `remote` beside a simulated driver.

mod common;

use common::{root, tacdiff, text};
use std::io::{BufRead, BufReader};
use std::net::{SocketAddr, UdpSocket};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use tacdiff_core::policy::{Policy, PolicyContext};
use tacdiff_policy_native::{NativeOptions, NativePolicy};
use tacdiff_policy_remote::{RemoteConfig, RemotePolicy};

const MODEL: &str = "trees/models/cuboid-df1/model.safetensors";

/// Observation k: 18 values in the range of the shipped model's training data.
fn observation(k: usize) -> [f32; 18] {
    std::array::from_fn(|i| ((k * 18 + i) as f32 * 0.71).sin() * if i < 6 { 5.0 } else { 0.02 })
}

#[test]
fn remote_against_the_serve_command_gets_the_backends_actions() {
    const SEED: u64 = 3;
    const ACTIONS: usize = 30;
    // The client's port: taken, read, freed, and taken again by the client below.
    let reply = UdpSocket::bind("127.0.0.1:0").and_then(|s| s.local_addr()).expect("a free port");
    let mut child = Command::new(env!("CARGO_BIN_EXE_tacdiff"))
        .args([
            "serve",
            MODEL,
            "--listen",
            "127.0.0.1:0",
            "--reply",
            &reply.to_string(),
            "--seed",
            &SEED.to_string(),
        ])
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("serve starts");
    // "serving MODEL (native) on 127.0.0.1:PORT, replying to ...".
    let mut lines = BufReader::new(child.stderr.take().expect("stderr"));
    let mut first = String::new();
    lines.read_line(&mut first).expect("serve's first line");
    let server: SocketAddr = first
        .split(" on ")
        .nth(1)
        .and_then(|s| s.split(',').next())
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or_else(|| panic!("no bound address in {first:?}"));
    let mut remote = RemotePolicy::new(RemoteConfig {
        send_to: server,
        listen_on: reply,
        max_age: Duration::from_secs(30),
    })
    .expect("client binds its port");
    remote.reset(0);

    let obs: Vec<[f32; 18]> = (0..ACTIONS + 6).map(observation).collect();
    let mut got = Vec::new();
    let t0 = Instant::now();
    for (k, o) in obs.iter().enumerate() {
        let mut input = [0f32; 36];
        input[..18].copy_from_slice(o);
        let ctx = PolicyContext { tick: k as u64, ..PolicyContext::default() };
        let mut a = remote.act_at(&input, &ctx).expect("fresh");
        if k >= 6 {
            let wait = Instant::now();
            while remote.stats().received < (k - 5) as u64 {
                assert!(
                    wait.elapsed() < Duration::from_secs(30),
                    "no action for tick {k}: {:?}",
                    remote.stats()
                );
                a = remote.act_at(&input, &ctx).expect("fresh");
            }
            got.push(a);
        }
    }
    let secs = t0.elapsed().as_secs_f64();
    // SIGTERM: the same clean stop as Ctrl-C.
    #[cfg(unix)]
    // SAFETY: signalling a child process this test started, by its id.
    unsafe {
        libc::kill(child.id() as libc::pid_t, libc::SIGTERM);
    }
    let out = child.wait_with_output().expect("serve ends");
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "serve: {stdout}");
    assert!(stdout.contains(&format!("served {ACTIONS} actions")), "{stdout}");

    let mut local =
        NativePolicy::load(&root().join(MODEL), NativeOptions { seed: SEED, ..NativeOptions::default() })
            .expect("model");
    let want: Vec<[f32; 6]> = (6..obs.len())
        .map(|k| {
            let mut x = [0f32; 36];
            x[..18].copy_from_slice(&obs[k]);
            x[18..].copy_from_slice(&obs[k - 6]);
            local.act(&x).expect("local action")
        })
        .collect();
    assert_eq!(got, want, "what `serve` sent is the native backend's action for the same inputs and seed");
    println!(
        "tacdiff serve (shipped cuboid-df1, native) <-> remote over loopback: {ACTIONS} actions in {secs:.3} s = {:.1} actions/s round trip (lockstep); {}",
        ACTIONS as f64 / secs,
        stdout.trim()
    );
}

#[test]
fn remote_is_refused_beside_a_simulated_driver() {
    let out = tacdiff(&[
        "run",
        "trees/tasks/cuboid-diffusion.yaml",
        "--trials",
        "1",
        "--set",
        "policy.backend=remote",
        "--set",
        "policy.params={listen_on: '127.0.0.1:0'}",
        "--json",
    ]);
    let all = format!("{}{}", text(&out.stdout), text(&out.stderr));
    assert!(all.contains("runs in real time only"), "{all}");
}
