//! End to end against a Franka protocol server the project did not write: franka-sim 1.1.7
//! (PyPI; MuJoCo behind the FCI v10 protocol) serving the scene `tacdiff sim export --seed N`
//! writes, driven by the cuboid expert task through `--set driver.plugin=franka`.
//!
//! The server cannot re-seed its hole, so each trial gets its own exported scene and a fresh
//! server; the driver moves the arm to that trial's start configuration first. The server's
//! communication-constraint and motion-limit checks stay on.
//!
//! Needs `.runtime/franka-sim/venv` (made by `.ci/setup`); skips with a printed reason without
//! it. `FRANKA_SIM_TRIALS` sets how many seeds (default 3); `cargo test --test franka_sim --
//! --nocapture` prints the success count and the link figures.

use std::io::{BufRead, BufReader};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use tacdiff_core::driver::{DriverError, LinkReport, RobotDriver};
use tacdiff_core::params::{ParamValue, Params};
use tacdiff_core::robot::{RobotModel, RobotState};
use tacdiff_core::spatial::JointVector;
use tacdiff_core::stop::StopRequest;
use tacdiff_driver_franka::{FrankaConfig, FrankaDriver, PARAMS};

/// One server at a time: the tests share two cores with the server's 1 kHz physics loop.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|p| p.into_inner())
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn server_bin() -> Option<PathBuf> {
    let p = root().join(".runtime/franka-sim/venv/bin/run-franka-sim-server");
    p.is_file().then_some(p)
}

fn free_port() -> u16 {
    // The port is free when asked; the server binds it a moment later (a race only with
    // another process picking the same ephemeral port in between).
    TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()).map(|a| a.port()).expect("a free port")
}

/// A running franka-sim; killed on drop.
struct Server {
    child: Child,
    log: mpsc::Receiver<String>,
    lines: Vec<String>,
}

impl Server {
    fn start(bin: &Path, scene: &Path, port: u16) -> Server {
        let mut child = Command::new(bin)
            .env("FR3_MJCF", scene)
            .args(["--no-gripper", "--enforce-comm-constraints", "--enforce-motion-limits", "--port"])
            .arg(port.to_string())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("franka-sim starts");
        let (tx, rx) = mpsc::channel();
        for stream in [
            child.stdout.take().map(|s| Box::new(s) as Box<dyn std::io::Read + Send>),
            child.stderr.take().map(|s| Box::new(s) as Box<dyn std::io::Read + Send>),
        ]
        .into_iter()
        .flatten()
        {
            let tx = tx.clone();
            std::thread::spawn(move || {
                for line in BufReader::new(stream).lines().map_while(Result::ok) {
                    if tx.send(line).is_err() {
                        break;
                    }
                }
            });
        }
        let mut s = Server { child, log: rx, lines: Vec::new() };
        let since = Instant::now();
        while !s.lines.iter().any(|l| l.contains("Server ready for new client connection")) {
            assert!(
                since.elapsed() < Duration::from_secs(60),
                "franka-sim did not start:\n{}",
                s.lines.join("\n")
            );
            if let Ok(l) = s.log.recv_timeout(Duration::from_millis(200)) {
                s.lines.push(l);
            }
        }
        s
    }

    fn drain(&mut self) -> &[String] {
        while let Ok(l) = self.log.try_recv() {
            self.lines.push(l);
        }
        &self.lines
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// `tacdiff sim export --seed`: the scene file, the start configuration and the peg tip's
/// distance from the flange along its axis (the TCP the driver's end-effector frame must name).
fn export(dir: &Path, seed: u64) -> (PathBuf, String, f64) {
    let scene = dir.join(format!("scene-{seed}.xml"));
    let out = Command::new(env!("CARGO_BIN_EXE_tacdiff"))
        .current_dir(root())
        .args(["sim", "export", "trees/tasks/cuboid-expert.yaml", "--seed", &seed.to_string(), "-o"])
        .arg(&scene)
        .output()
        .expect("tacdiff runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "sim export failed: {stdout}{}", String::from_utf8_lossy(&out.stderr));
    let q = stdout
        .lines()
        .find_map(|l| l.split_once("start_q ").map(|(_, q)| q.trim().to_string()))
        .expect("sim export --seed prints start_q");
    let xml = std::fs::read_to_string(&scene).expect("scene written");
    // The peg body sits in the hand frame at its tip; the hand is at the flange.
    let peg = xml.split("<body name=\"peg\" pos=\"0 0 ").nth(1).expect("a peg body");
    let tip: f64 = peg.split('"').next().and_then(|v| v.parse().ok()).expect("the peg's offset");
    (scene, q, tip)
}

/// A server on the nominal cuboid scene for the driver-level tests, with its temp folder, or a
/// printed reason why not.
fn idle_server(name: &str) -> Option<(Server, u16, TempDir)> {
    let Some(bin) = server_bin() else {
        println!("skipped: franka-sim is not installed (.runtime/franka-sim/venv); run .ci/setup");
        return None;
    };
    let dir = TempDir::new(name);
    let (scene, _, _) = export(&dir.0, 100_000);
    let port = free_port();
    Some((Server::start(&bin, &scene, port), port, dir))
}

/// A temporary folder, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> Self {
        let d = std::env::temp_dir().join(format!("tacdiff-franka-sim-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("temp dir");
        Self(d)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[test]
fn cuboid_expert_against_franka_sim() {
    let _serial = serial();
    let Some(bin) = server_bin() else {
        println!("skipped: franka-sim is not installed (.runtime/franka-sim/venv); run .ci/setup");
        return;
    };
    let trials: u64 = std::env::var("FRANKA_SIM_TRIALS").ok().and_then(|v| v.parse().ok()).unwrap_or(3);
    let dir = std::env::temp_dir().join(format!("tacdiff-franka-sim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let mut successes = 0;
    let mut ended_by_robot = 0;
    let mut link = LinkReport { min_success_rate: 1.0, ..LinkReport::default() };
    for seed in 100_000..100_000 + trials {
        let (scene, start_q, tip) = export(&dir, seed);
        let port = free_port();
        let mut server = Server::start(&bin, &scene, port);
        let out = Command::new(env!("CARGO_BIN_EXE_tacdiff"))
            .current_dir(root())
            .env("RUST_LOG", "tacdiff_driver_franka=info")
            .args(["run", "trees/tasks/cuboid-expert.yaml", "--trials", "1", "--seed", &seed.to_string()])
            .arg("--trace")
            .arg(dir.join("traces"))
            .args(["--set", "driver.plugin=franka"])
            .args(["--set", &format!("driver.params.address=127.0.0.1:{port}")])
            .args(["--set", "driver.params.realtime=ignore"])
            // franka-sim serves an FR3 URDF; the scene is a Panda: use the built-in FER model.
            .args(["--set", "driver.params.model=fer"])
            .args(["--set", "driver.params.move_to_start=true"])
            .args(["--set", &format!("driver.params.start_q={start_q}")])
            // franka-sim's F_T_NE is the identity: NE_T_EE is the hand (-pi/4 about z) and the peg.
            .args(["--set", &format!("driver.params.ee_xyz_m=[0, 0, {tip}]")])
            .args(["--set", "driver.params.ee_rpy_rad=[0, 0, -0.7853981633974483]"])
            .args(["--set", "driver.params.torque_rate_nm_s=400"])
            // franka-sim publishes no external wrench: the driver's momentum observer stands in.
            .args(["--set", "driver.params.external_wrench=observer"])
            // The 100 Hz low-pass adds lag to a loop franka-sim already delays by a tick.
            .args(["--set", "driver.params.cutoff_hz=1000"])
            .output()
            .expect("tacdiff runs");
        let stdout = String::from_utf8_lossy(&out.stdout).to_string();
        let stderr = String::from_utf8_lossy(&out.stderr).to_string();
        let row =
            stdout.lines().find(|l| l.contains(&format!("seed {seed}"))).unwrap_or_default().to_string();
        assert!(
            !row.is_empty(),
            "seed {seed}: no trial row; the driver did not run:\n{stdout}\n{stderr}\nserver:\n{}",
            server.drain().join("\n")
        );
        println!("{}", row.trim());
        if row.contains(" success ") {
            successes += 1;
        }
        if row.contains("robot stopped the motion") {
            ended_by_robot += 1;
        }
        // "link: N states, L lost, R late replies, V communication-constraint violations, ..."
        let stats = stdout.lines().find_map(|l| l.trim().strip_prefix("link: ")).unwrap_or_default();
        println!("  link: {stats}");
        let figure = |after: &str| -> u64 {
            stats
                .split(", ")
                .find(|part| part.ends_with(after))
                .and_then(|part| part.split(' ').next())
                .and_then(|n| n.parse().ok())
                .unwrap_or(0)
        };
        let trial = LinkReport {
            ticks: figure(" states"),
            lost_states: figure(" lost"),
            late_replies: figure(" late replies"),
            violations: figure(" communication-constraint violations"),
            min_success_rate: stats.rsplit(' ').next().and_then(|v| v.parse().ok()).unwrap_or(f64::NAN),
        };
        link.merge(&trial);
        for l in server.drain().iter().filter(|l| l.contains("violat") || l.contains("ERROR")) {
            println!("  server: {l}");
        }
        // The driver's stack ran ticks through the real protocol: a row, the link figures and
        // the robot's time all came back.
        assert!(trial.ticks > 0, "seed {seed}: no link figures in the summary:\n{stdout}\n{stderr}");
        // The robot's last states beside the trace: a header and one row per state, up to the
        // ring's 500.
        let recent = std::fs::read_to_string(dir.join("traces").join(format!("trace-seed-{seed}.robot.csv")))
            .expect("the robot's last states are saved beside the trace");
        let rows = recent.lines().count() as u64 - 1;
        assert!(recent.starts_with("time_s,q1_rad,"), "{}", recent.lines().next().unwrap_or_default());
        // The state that arrives while the executor finishes the trial is counted, never read.
        let kept = trial.ticks.min(500);
        assert!(rows <= kept && rows + 1 >= kept, "{rows} rows of the robot's last states, {kept} expected");
    }
    println!(
        "franka-sim cuboid-expert: {successes} / {trials} succeeded; {ended_by_robot} ended by the robot; link: {link}"
    );
    let _ = std::fs::remove_dir_all(&dir);
    assert!(link.ticks > 0, "no control tick reached the robot");
    // Measured with the tick optimised in test builds (Cargo.toml's dev profile): 3 / 3 in a
    // debug build and 10 / 10 in release on this 2-core machine under a load of 7-10. One
    // trial may be lost to the host (a missed command window that the server ends the motion
    // on); more is a regression of the driver or the executor.
    assert!(successes + 1 >= trials, "{successes} / {trials} succeeded against franka-sim");
}

fn driver(port: u16, extra: &[(&str, ParamValue)]) -> FrankaDriver {
    let mut p = Params::defaults(PARAMS);
    p.set("address", ParamValue::Text(format!("127.0.0.1:{port}")));
    p.set("realtime", ParamValue::Text("ignore".into()));
    p.set("model", ParamValue::Text("fer".into()));
    p.set("torque_rate_nm_s", ParamValue::Scalar(400.0));
    for (k, v) in extra {
        p.set(k, v.clone());
    }
    let config = FrankaConfig::from_params(&p).expect("config");
    FrankaDriver::connect(&config).expect("connects to franka-sim")
}

/// Runs zero-torque ticks until the driver reports an error or `limit` passes; returns the
/// error and how many ticks ran.
fn run_until_error(
    d: &mut FrankaDriver,
    limit: Duration,
    mut each: impl FnMut(u64),
) -> (Option<DriverError>, u64) {
    let (mut s, mut m) = (RobotState::default(), RobotModel::default());
    let since = Instant::now();
    let mut ticks = 0;
    while since.elapsed() < limit {
        if let Err(e) = d.read(&mut s, &mut m) {
            return (Some(e), ticks);
        }
        each(ticks);
        if let Err(e) = d.write(&JointVector::zeros()) {
            return (Some(e), ticks);
        }
        ticks += 1;
    }
    (None, ticks)
}

#[test]
fn a_stop_from_another_thread_ends_the_trial_with_the_robots_reason() {
    let _serial = serial();
    let Some(srv) = idle_server("stop") else { return };
    let mut d = driver(srv.1, &[]);
    d.start_trial(0).expect("torque control starts");
    let stop = d.stop_handle();
    let stopper = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(300));
        let at = Instant::now();
        stop.stop().expect("stop accepted");
        at
    });
    let (err, ticks) = run_until_error(&mut d, Duration::from_secs(5), |_| {});
    let stopped_at = stopper.join().expect("stopper");
    let ended = Instant::now();
    d.finish_trial();
    let err = err.expect("the stop ends the trial");
    println!("stop after {ticks} ticks: {err}; ended {:?} after the stop", ended - stopped_at);
    assert!(matches!(err, DriverError::Robot(_)), "not the robot's stop: {err:?}");
    assert!(err.to_string().contains("preempted"), "{err}");
    assert!(ticks > 100, "the loop ran before the stop: {ticks} ticks");
    assert!(
        ended - stopped_at < Duration::from_millis(500),
        "the trial ended {:?} after the stop",
        ended - stopped_at
    );
    // The robot takes a new trial after a stop.
    d.start_trial(1).expect("a new trial starts");
    let (err, ticks) = run_until_error(&mut d, Duration::from_millis(200), |_| {});
    d.finish_trial();
    assert!(err.is_none(), "{err:?}");
    assert!(ticks > 50, "{ticks}");
}

#[test]
fn a_reflex_ends_the_trial_with_its_reason_and_recovery_clears_it() {
    let _serial = serial();
    let Some(srv) = idle_server("reflex") else { return };
    // Rate limiting off so that the torque step below reaches the robot, which refuses it.
    let mut d =
        driver(srv.1, &[("limit_rate", ParamValue::Bool(false)), ("cutoff_hz", ParamValue::Scalar(1000.0))]);
    d.start_trial(0).expect("torque control starts");
    let (mut s, mut m) = (RobotState::default(), RobotModel::default());
    let mut err = None;
    for i in 0..2000 {
        if let Err(e) = d.read(&mut s, &mut m) {
            err = Some(e);
            break;
        }
        // 5 Nm in one tick on joint 7: 5000 Nm/s, five times the robot's torque-rate limit.
        let mut tau = JointVector::zeros();
        if i >= 100 {
            tau[6] = 5.0;
        }
        if let Err(e) = d.write(&tau) {
            err = Some(e);
            break;
        }
    }
    d.finish_trial();
    let err = err.expect("the robot's reflex ends the trial");
    println!("reflex: {err}");
    assert!(matches!(err, DriverError::Robot(_)), "{err:?}");
    assert!(err.to_string().contains("controller_torque_discontinuity"), "{err}");
    d.recover().expect("automatic error recovery");
    d.start_trial(1).expect("a trial starts after recovery on the same connection");
    let (err, ticks) = run_until_error(&mut d, Duration::from_millis(200), |_| {});
    d.finish_trial();
    assert!(err.is_none(), "{err:?}");
    assert!(ticks > 50, "{ticks}");
    // Recovery through the CLI, as an operator would run it; the FCI takes one client at a
    // time, so the trial's connection closes first.
    drop(d);
    let out = Command::new(env!("CARGO_BIN_EXE_tacdiff"))
        .args(["robot", "recover", "--address", &format!("127.0.0.1:{}", srv.1)])
        .output()
        .expect("tacdiff runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("automatic error recovery done"));
    let mut d = driver(srv.1, &[]);
    d.start_trial(1).expect("a trial starts after recovery");
    let (err, ticks) = run_until_error(&mut d, Duration::from_millis(200), |_| {});
    d.finish_trial();
    assert!(err.is_none(), "{err:?}");
    assert!(ticks > 50, "{ticks}");
}

#[test]
fn non_finite_torques_are_refused_before_sending() {
    let _serial = serial();
    let Some(srv) = idle_server("nan") else { return };
    let mut d = driver(srv.1, &[]);
    d.start_trial(0).expect("torque control starts");
    let (mut s, mut m) = (RobotState::default(), RobotModel::default());
    d.read(&mut s, &mut m).expect("a state");
    let mut tau = JointVector::zeros();
    tau[3] = f64::NAN;
    let err = d.write(&tau).expect_err("NaN refused");
    assert!(matches!(err, DriverError::Fault(_)), "{err:?}");
    assert!(err.to_string().contains("non-finite torque command refused before sending (joint 4"), "{err}");
    d.finish_trial();
    // The state and model came through the protocol: the TCP is where the scene's start pose
    // puts it (0.5, 0, 0.12 in the base frame) only once the arm is moved there, so check what
    // holds anywhere: a finite pose, a symmetric positive mass matrix and Earth's gravity.
    assert!(s.q.iter().all(|v| v.is_finite()));
    assert!((m.mass - m.mass.transpose()).norm() < 1e-9 && m.mass[(0, 0)] > 0.0);
    assert!(m.gravity.norm() > 1.0, "g(q) = {}", m.gravity);
}

#[test]
fn a_stop_request_from_another_thread_ends_the_motion_on_the_control_thread() {
    let _serial = serial();
    let Some(srv) = idle_server("stop-request") else { return };
    let mut d = driver(srv.1, &[]);
    let stop = StopRequest::new();
    d.watch_stop(&stop);
    d.start_trial(0).expect("torque control starts");
    let asker = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(300));
            stop.request();
            Instant::now()
        })
    };
    // An executor that ignores the flag (here: zero torques regardless): the control thread
    // ends the motion itself once the grace for the executor's own stop has passed.
    let (err, ticks) = run_until_error(&mut d, Duration::from_secs(5), |_| {});
    let asked_at = asker.join().expect("asker");
    let after = asked_at.elapsed();
    d.finish_trial();
    let err = err.expect("the stop request ends the trial");
    println!("stop request after {ticks} ticks: {err}; ended {after:?} after the request");
    assert!(err.to_string().contains("stop requested"), "{err}");
    assert!(
        after > Duration::from_millis(1400) && after < Duration::from_millis(2500),
        "ended {after:?} after the request"
    );
    // The robot takes a new trial once the flag is cleared.
    stop.clear();
    d.start_trial(1).expect("a new trial starts");
    let (err, ticks) = run_until_error(&mut d, Duration::from_millis(200), |_| {});
    d.finish_trial();
    assert!(err.is_none(), "{err:?}");
    assert!(ticks > 50, "{ticks}");
}

#[test]
fn recovery_gives_up_with_a_clear_error_while_another_client_holds_the_robot() {
    let _serial = serial();
    let Some(srv) = idle_server("held") else { return };
    let d = driver(srv.1, &[]);
    let started = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_tacdiff"))
        .args(["robot", "recover", "--address", &format!("127.0.0.1:{}", srv.1), "--timeout-s", "2"])
        .output()
        .expect("tacdiff runs");
    let took = started.elapsed();
    drop(d);
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("recover while held: {:?} after {took:?}: {}", out.status.code(), stderr.trim());
    assert!(!out.status.success(), "recovery claimed success while another client held the robot");
    assert!(
        stderr.contains("no answer from the robot") && stderr.contains("one client at a time"),
        "{stderr}"
    );
    assert!(took < Duration::from_secs(5), "took {took:?}");
}
