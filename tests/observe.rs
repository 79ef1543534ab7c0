//! What a user sees of a run: `tacdiff trace plot`, `-v` logging, `run --min-success`, the exit
//! status of a run whose trials all errored, and the JSON vocabulary shared by the commands.

use std::process::{Command, Output};

mod common;
use common::{root, tacdiff, text};

const TASK: &str = "trees/tasks/point-mass-expert.yaml";

fn scratch(name: &str) -> std::path::PathBuf {
    common::scratch("observe", name)
}

/// The binary with `args` and without `RUST_LOG`, so that only the flags set the log level.
fn logged(args: &[&str], rust_log: Option<&str>) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_tacdiff"));
    c.args(args).current_dir(root()).env_remove("TACDIFF_PLUGIN_PATH").env_remove("RUST_LOG");
    if let Some(v) = rust_log {
        c.env("RUST_LOG", v);
    }
    c.output().expect("tacdiff runs")
}

/// Width and height from a PNG's header.
fn png_size(path: &std::path::Path) -> (u32, u32) {
    let b = std::fs::read(path).expect("png written");
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{} is not a PNG", path.display());
    let word = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (word(16), word(20))
}

#[test]
fn a_traced_trial_plots_and_a_bad_trace_is_a_located_error() {
    let dir = scratch("trace");
    let d = dir.display().to_string();
    let out = tacdiff(&["run", TASK, "--trials", "1", "--seed", "3", "--trace", &d]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let csv = dir.join("trace-seed-3.csv");
    // The trial's summary beside the trace, in the vocabulary of `run --json`.
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("trace-seed-3.json")).expect("summary"))
            .expect("json");
    assert_eq!(summary["schema_version"], 1);
    assert_eq!(summary["seed"], 3);
    assert_eq!(summary["reason"]["kind"], "success");
    let end = summary["end"].as_str().expect("end").to_string();
    let png = dir.join("trial.png");
    let out = tacdiff(&["trace", "plot", &csv.display().to_string(), "-o", &png.display().to_string()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(text(&out.stdout).trim(), png.display().to_string());
    assert_eq!(png_size(&png), (1600, 1400));
    assert!(std::fs::metadata(&png).map(|m| m.len()).unwrap_or(0) > 20_000, "an empty picture");
    assert!(end.starts_with("success in contact"), "{end}");

    // One field of line 5 is not a number: the file, line and column are named; no picture.
    let good = std::fs::read_to_string(&csv).expect("trace");
    let bad: Vec<String> = good
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i != 4 {
                return l.to_string();
            }
            let mut f: Vec<&str> = l.split(',').collect();
            f[2] = "oops";
            f.join(",")
        })
        .collect();
    let bad_csv = dir.join("bad.csv");
    std::fs::write(&bad_csv, bad.join("\n")).expect("write");
    let bad_png = dir.join("bad.png");
    let out =
        tacdiff(&["trace", "plot", &bad_csv.display().to_string(), "-o", &bad_png.display().to_string()]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        text(&out.stderr),
        format!("error: {}:5: column `f_ext_y` (field 3): `oops` is not a number\n", bad_csv.display())
    );
    assert!(!bad_png.exists());
    // Not a trace at all.
    std::fs::write(&bad_csv, "a,b\n1,2\n").expect("write");
    let out =
        tacdiff(&["trace", "plot", &bad_csv.display().to_string(), "-o", &bad_png.display().to_string()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains(&format!("{}:1: no column `time_s`", bad_csv.display())));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn verbose_logs_trials_and_node_transitions_that_quiet_and_default_do_not() {
    let args = ["run", TASK, "--trials", "1"];
    let with = |flag: &str| {
        let mut a = vec![flag];
        a.extend(args);
        let out = logged(&a, None);
        assert!(out.status.success(), "{flag}: {}", text(&out.stderr));
        text(&out.stderr)
    };
    let default = text(&logged(&args, None).stderr);
    let quiet = with("-q");
    let v = with("-v");
    let vv = with("-vv");
    for (name, s) in [("default", &default), ("-q", &quiet)] {
        assert!(!s.contains("trial starting") && !s.contains("node "), "{name} logged: {s}");
    }
    assert!(v.contains("seed 0: trial starting (point-mass-expert)"), "{v}");
    assert!(v.contains("seed 0: trial ended, success at"), "{v}");
    assert!(!v.contains("node approach"), "-v logged the transitions: {v}");
    assert!(vv.contains("node approach") && vv.contains("node contact"), "{vv}");
    let env = text(&logged(&args, Some("tacdiff=debug")).stderr);
    assert!(env.contains("node contact"), "RUST_LOG was ignored: {env}");
}

#[test]
fn min_success_fails_a_run_below_the_floor() {
    // 50 ms cannot insert: every trial ends at the time limit.
    let short = ["run", TASK, "--trials", "2", "--set", "time_limit_s=0.05"];
    let out = tacdiff(&[&short[..], &["--min-success", "0.5"]].concat());
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("error: success rate 0.000 (0 of 2 trials) is below --min-success 0.5"),
        "{}",
        text(&out.stderr)
    );
    // The table is still printed.
    assert!(text(&out.stdout).contains("0 / 2 succeeded"), "{}", text(&out.stdout));
    let out = tacdiff(&[&short[..], &["--min-success", "0"]].concat());
    assert!(out.status.success(), "{}", text(&out.stderr));
    let out = tacdiff(&["run", TASK, "--trials", "2", "--min-success", "1", "--json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let out = tacdiff(&["run", TASK, "--min-success", "90"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("a fraction in [0, 1]"), "{}", text(&out.stderr));
}

#[test]
fn a_run_whose_every_trial_errored_exits_non_zero() {
    let out = tacdiff(&[
        "run",
        TASK,
        "--trials",
        "2",
        "--seed",
        "0",
        "--set",
        "faults=[{kind: driver_error, at_s: 0.1}]",
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains("error: no trial ran: all 2 ended in an error (first: seed 0: error: driver fault: communication with the robot lost"),
        "{stderr}"
    );
    // One trial that errors among good ones is a failed trial, not a failed run.
    let out = tacdiff(&["run", TASK, "--trials", "2", "--set", "faults=[{kind: driver_error, at_s: 5}]"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
}

#[test]
fn run_and_dataset_info_share_the_json_vocabulary() {
    let out = tacdiff(&["run", TASK, "--trials", "1", "--seed", "0", "--json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let run: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(run["schema_version"], 1);
    let trial = &run["results"][0];
    let dir = scratch("vocabulary");
    let d = dir.join("demos").display().to_string();
    let out = tacdiff(&["collect", TASK, "--episodes", "1", "--out", &d]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let out = tacdiff(&["dataset", "info", &d, "--json", "--episodes"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(info["schema_version"], run["schema_version"]);
    let episode = &info["episode_list"][0];
    // The same trial (seed 0) told in the same words.
    assert_eq!(episode["seed"], trial["seed"]);
    assert_eq!(episode["time_s"], trial["time_s"]);
    assert!(episode.get("duration_s").is_none() && trial.get("reason_text").is_none());
    let keys = |v: &serde_json::Value| v.as_object().map(|m| m.keys().cloned().collect::<Vec<_>>());
    assert_eq!(keys(&episode["reason"]), keys(&trial["reason"]));
    assert_eq!(keys(&trial["reason"]), Some(vec!["detail".into(), "kind".into(), "text".into()]));
    assert_eq!(episode["reason"]["kind"], trial["reason"]["kind"]);
    assert_eq!(episode["reason"]["text"], trial["reason"]["text"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn snapshot_titles_only_the_end_with_the_outcome() {
    let dir = scratch("snapshot");
    let d = dir.display().to_string();
    let out = tacdiff(&["sim", "snapshot", "trees/tasks/cuboid-expert.yaml", "--seed", "100000", "-o", &d]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    let line = |name: &str| stdout.lines().find(|l| l.contains(name)).unwrap_or_default().to_string();
    let (start, end) = (line("seed-100000-start.png"), line("seed-100000-end.png"));
    assert!(start.ends_with("start (t = 0.00 s)"), "{stdout}");
    assert!(
        end.contains(", end (t = ") && (end.ends_with("success)") || end.ends_with("failure)")),
        "{stdout}"
    );
    for name in ["seed-100000-start.png", "seed-100000-end.png"] {
        assert_eq!(png_size(&dir.join(name)), (1000, 560));
    }
    let _ = std::fs::remove_dir_all(&dir);
}
