//! Rerun recordings end to end: `tacdiff run --rerun` and `tacdiff dataset view` write .rrd files
//! that Rerun's own Python SDK (rerun-sdk in `.runtime/rerun/venv`, made by `.ci/setup`) reads
//! back with the entity paths, the ticks and the values of the trace CSV and the dataset.
//! Skips with a printed reason when that venv is absent; the missing-SDK error is tested always.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::{root, scratch, tacdiff, text};

fn python() -> Option<PathBuf> {
    let p = root().join(".runtime/rerun/venv/bin/python");
    if p.is_file() {
        Some(p)
    } else {
        println!("skipped: rerun-sdk is not installed (.runtime/rerun/venv); run .ci/setup");
        None
    }
}

/// The recording as tests/rerun_read.py reads it with the SDK.
fn read_back(python: &Path, rrd: &Path, extra: &[&str]) -> Value {
    let out = Command::new(python)
        .arg(root().join("tests/rerun_read.py"))
        .arg(rrd)
        .args(extra)
        .output()
        .expect("python runs");
    assert!(out.status.success(), "read-back failed: {}", text(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("read-back JSON")
}

fn rows<'a>(v: &'a Value, entity: &str) -> &'a [Value] {
    v["entities"][entity]["rows"].as_array().map_or(&[], Vec::as_slice)
}

/// Columns of a trace CSV by name.
fn csv_columns(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let body = std::fs::read_to_string(path).expect("trace CSV");
    let mut lines = body.lines();
    let header: Vec<String> = lines.next().expect("header").split(',').map(str::to_string).collect();
    let rows = lines.map(|l| l.split(',').map(str::to_string).collect()).collect();
    (header, rows)
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-6 * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn a_trial_recording_holds_the_scene_the_wrenches_and_the_tree_of_its_trace() {
    let Some(py) = python() else { return };
    let dir = scratch("rerun", "trial");
    let rrd = dir.join("trial.rrd");
    let traces = dir.join("traces");
    let out = tacdiff(&[
        "run",
        "trees/tasks/cuboid-expert.yaml",
        "--trials",
        "1",
        "--set",
        "time_limit_s=1.2",
        "--trace",
        &traces.display().to_string(),
        "--rerun",
        &rrd.display().to_string(),
        "--json",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let summary: Value = serde_json::from_slice(&out.stdout).expect("json");
    let seed = summary["results"][0]["seed"].as_u64().expect("seed");
    assert_eq!(summary["recordings"].as_array().map(Vec::len), Some(1), "{summary}");
    let (header, csv) = csv_columns(&traces.join(format!("trace-seed-{seed}.csv")));
    let col = |n: &str| header.iter().position(|h| h == n).unwrap_or_else(|| panic!("no column {n}"));
    let num = |r: usize, n: &str| csv[r][col(n)].parse::<f64>().expect("number");

    let v = read_back(&py, &rrd, &[]);
    // The id carries a stamp of the run, so that the viewer keeps two runs apart.
    let id = v["recordings"][0].as_str().unwrap_or("");
    assert!(id.starts_with(&format!("cuboid-expert-seed-{seed}-")), "{id}");
    for e in [
        "/world/tcp",
        "/world/tcp/f_ext",
        "/world/tcp/feed_forward",
        "/plots/f_ext/f_ext_z",
        "/plots/policy_vs_filter/fz/policy_raw",
        "/plots/policy_vs_filter/fz/filtered",
        "/plots/depth_m",
        "/plots/stiffness/z",
        "/tree/primitive",
        "/tree/phase",
        "/log",
    ] {
        assert!(
            !rows(&v, e).is_empty(),
            "no rows at {e}: {:?}",
            v["entities"].as_object().map(|m| m.keys().collect::<Vec<_>>())
        );
    }
    // The peg and the hole as geometry from the object file.
    assert!(v["entities"]["/world/tcp/peg"]["static"].to_string().contains("Mesh3D:vertex_positions"));
    assert!(v["entities"]["/world/hole/walls"]["static"].to_string().contains("LineStrips3D:strips"));

    // One row per tick, ticks 0..n, for the pose and every scalar series.
    let n = csv.len();
    assert!(n > 500, "{n} ticks in the trace");
    for e in ["/world/tcp", "/plots/f_ext/f_ext_z", "/plots/stiffness/z"] {
        let r = rows(&v, e);
        assert_eq!(r.len(), n, "{e}");
        assert_eq!(r[n - 1][0].as_u64(), Some(n as u64 - 1), "{e}");
    }
    // Values against the CSV: the external wrench where it is largest, as a series and as the
    // arrow at the TCP (0.002 m per N); the policy output and the filtered wrench, the depth.
    let fz = rows(&v, "/plots/f_ext/f_ext_z");
    let k = (0..n).max_by(|&a, &b| num(a, "f_ext_z").abs().total_cmp(&num(b, "f_ext_z").abs())).unwrap_or(0);
    assert!(num(k, "f_ext_z").abs() > 0.1, "no contact force in {n} ticks");
    assert!(
        close(fz[k][1].as_f64().unwrap_or(f64::NAN), num(k, "f_ext_z")),
        "{} vs {}",
        fz[k][1],
        num(k, "f_ext_z")
    );
    let arrow = rows(&v, "/world/tcp/f_ext")[k][1][2].as_f64().unwrap_or(f64::NAN);
    assert!((arrow - 0.002 * num(k, "f_ext_z")).abs() < 1e-6 * (1.0 + arrow.abs()), "arrow {arrow}");
    for (e, c) in [
        ("/plots/policy_vs_filter/fz/policy_raw", "df_fz"),
        ("/plots/policy_vs_filter/fz/filtered", "ff_fz"),
        ("/plots/depth_m", "depth_m"),
        ("/plots/stiffness/z", "k_z_n_per_m"),
    ] {
        let x = rows(&v, e)[n / 2][1].as_f64().unwrap_or(f64::NAN);
        assert!(close(x, num(n / 2, c)), "{e} at tick {}: {x} vs {}", n / 2, num(n / 2, c));
    }
    // The tree: the primitive as a state time line, changing where the CSV's column changes,
    // and the node statuses.
    let prim_col = col("primitive");
    let changes: Vec<(u64, &str)> = (0..n)
        .filter(|&i| i == 0 || csv[i][prim_col] != csv[i - 1][prim_col])
        .map(|i| (i as u64, csv[i][prim_col].as_str()))
        .collect();
    let states: Vec<(u64, &str)> = rows(&v, "/tree/primitive")
        .iter()
        .map(|r| (r[0].as_u64().unwrap_or(u64::MAX), r[1].as_str().unwrap_or("")))
        .collect();
    assert_eq!(states, changes);
    assert!(changes.len() >= 2, "the trial should leave the approach: {changes:?}");
    let nodes: Vec<&String> = v["entities"]
        .as_object()
        .map(|m| m.keys().filter(|k| k.starts_with("/tree/nodes/")).collect())
        .unwrap_or_default();
    let approach = nodes.iter().find(|k| k.ends_with("_approach")).expect("the approach node");
    let st: Vec<&str> = rows(&v, approach).iter().filter_map(|r| r[1].as_str()).collect();
    assert_eq!(st, ["running", "success"], "{approach}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn several_trials_get_one_recording_each_with_the_seed_in_its_name() {
    let Some(py) = python() else { return };
    let dir = scratch("rerun", "several");
    let base = dir.join("pm.rrd");
    let out = tacdiff(&[
        "run",
        "trees/tasks/point-mass-expert.yaml",
        "--trials",
        "2",
        "--seed",
        "5",
        "--set",
        "time_limit_s=0.05",
        "--rerun",
        &base.display().to_string(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(!base.exists());
    for seed in [5, 6] {
        let f = dir.join(format!("pm-seed-{seed}.rrd"));
        let v = read_back(&py, &f, &[]);
        let id = v["recordings"][0].as_str().unwrap_or("");
        assert!(id.starts_with(&format!("point-mass-expert-seed-{seed}-")), "{id}");
        // The point-mass task names no object: the TCP and its wrenches, no peg.
        assert_eq!(rows(&v, "/world/tcp").len(), 50, "{}", f.display());
        assert!(v["entities"].get("/world/tcp/peg").is_none());
        assert!(text(&out.stdout).contains(&f.display().to_string()), "{}", text(&out.stdout));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_dataset_episode_recording_holds_its_frames() {
    let Some(py) = python() else { return };
    let dir = scratch("rerun", "dataset");
    let data = dir.join("demos");
    let data_s = data.display().to_string();
    let out =
        tacdiff(&["collect", "trees/tasks/point-mass-expert.yaml", "--episodes", "2", "--out", &data_s]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let rrd = dir.join("ep1.rrd");
    let out = tacdiff(&["dataset", "view", &data_s, "--episode", "1", "--rerun", &rrd.display().to_string()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let info = tacdiff(&["dataset", "info", &data_s, "--json", "--episodes"]);
    let info: Value = serde_json::from_slice(&info.stdout).expect("info json");
    let ep = &info["episode_list"][1];
    let file = data.join(format!(
        "data/chunk-{:03}/file-{:03}.parquet",
        ep["chunk_index"].as_u64().unwrap_or(0),
        ep["file_index"].as_u64().unwrap_or(0)
    ));
    let v = read_back(&py, &rrd, &["--parquet", &file.display().to_string(), "--episode", "1"]);
    let frames = ep["length"].as_u64().expect("length") as usize;
    assert!(frames > 100, "{frames} frames");
    assert_eq!(v["parquet_frames"].as_array().map(Vec::len), Some(frames));
    for e in
        ["/world/tcp", "/plots/f_ext/f_ext_z", "/plots/f_in/f_in_z", "/plots/twist/v_z", "/plots/depth_m"]
    {
        assert_eq!(rows(&v, e).len(), frames, "{e}");
    }
    assert!(!rows(&v, "/tree/phase").is_empty());
    // The action (F_ff) against the Parquet file as pyarrow reads it.
    let ff = rows(&v, "/plots/policy_vs_filter/fz/filtered");
    for k in [0, frames / 2, frames - 1] {
        let want = v["parquet_action"][k][2].as_f64().unwrap_or(f64::NAN);
        let got = ff[k][1].as_f64().unwrap_or(f64::NAN);
        assert!((want - got).abs() <= 1e-6 * (1.0 + want.abs()), "frame {k}: {got} vs {want}");
    }
    // A missing episode is an error naming it.
    let out = tacdiff(&["dataset", "view", &data_s, "--episode", "9", "--rerun", &rrd.display().to_string()]);
    assert!(!out.status.success());
    assert!(text(&out.stderr).contains("no episode 9"), "{}", text(&out.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn rerun_connect_sends_each_trial_to_a_running_viewer() {
    let Some(py) = python() else { return };
    let dir = scratch("rerun", "connect");
    // The wheel's viewer binary as a gRPC server that saves what it receives (no window, no
    // GPU). The binary itself, not the venv's `rerun` script, which would leave it running
    // when killed.
    let bin = Command::new(&py)
        .args([
            "-c",
            "import os, rerun_cli; print(os.path.join(os.path.dirname(rerun_cli.__file__), 'rerun'))",
        ])
        .output()
        .expect("python runs");
    let bin = PathBuf::from(text(&bin.stdout).trim());
    assert!(bin.is_file(), "no viewer binary at {}", bin.display());
    let port =
        std::net::TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()).expect("a free port").port();
    let saved = dir.join("received.rrd");
    let mut server = Command::new(&bin)
        .args(["--port", &port.to_string(), "--save"])
        .arg(&saved)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("rerun server starts");
    let addr = format!("127.0.0.1:{port}");
    let mut out = None;
    for _ in 0..50 {
        if std::net::TcpStream::connect(&addr).is_ok() {
            out = Some(tacdiff(&[
                "run",
                "trees/tasks/point-mass-expert.yaml",
                "--trials",
                "2",
                "--set",
                "time_limit_s=0.05",
                "--rerun-connect",
                &addr,
            ]));
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    // SIGTERM: the server ends its file cleanly.
    let _ = Command::new("kill").arg(server.id().to_string()).status();
    let _ = server.wait();
    let out = out.expect("the server listened");
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v = read_back(&py, &saved, &[]);
    let ids: Vec<&str> =
        v["recordings"].as_array().map(|a| a.iter().filter_map(Value::as_str).collect()).unwrap_or_default();
    assert_eq!(ids.len(), 2, "{ids:?}");
    for (id, seed) in ids.iter().zip([0, 1]) {
        assert!(id.starts_with(&format!("point-mass-expert-seed-{seed}-")), "{ids:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn without_the_sdk_a_recording_is_refused_before_any_trial_runs() {
    let dir = scratch("rerun", "nosdk");
    let rrd = dir.join("x.rrd");
    let out = Command::new(env!("CARGO_BIN_EXE_tacdiff"))
        .args(["run", "trees/tasks/point-mass-expert.yaml", "--trials", "1", "--rerun"])
        .arg(&rrd)
        .current_dir(root())
        .env("TACDIFF_RERUN_PYTHON", dir.join("no-such-python"))
        .output()
        .expect("tacdiff runs");
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(err.contains("rerun-sdk 0.36.3") && err.contains("setup-rerun-sdk.sh"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(text(&out.stdout).is_empty(), "a trial ran: {}", text(&out.stdout));
    assert!(!rrd.exists());
    let _ = std::fs::remove_dir_all(&dir);
}
