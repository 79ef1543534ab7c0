//! The equivalent action replayed on the MuJoCo Panda: expert episodes collected with
//! `--equivalent-for` a policy tree of the paper's shape (approach, contact, policy_insert),
//! then played back through that tree by the `replay` backend at 1 kHz with the `hold` filter,
//! same seeds. a_eq sends the expert's commanded wrench again: the replay follows the
//! expert's TCP exactly after the switch and inserts; the expert's raw feed-forward under
//! policy_insert's impedance does not.
//!
//! The policy tree is the paper's with the released script's K_p [500, 500, 800, 100, 100,
//! 100]. With the shipped tree's K_p (800 Nm/rad about every axis) a_eq has to cancel the
//! spring pulling the expert's 0.16 rad tilt back: |tau_y| reaches 104 Nm, beyond the 15 Nm
//! feed-forward default and the 100 Nm ceiling a task may widen it to, so the safety monitor
//! stops that replay during the tilt (measured: 0/20, every trial a feed-forward stop).
//!
//! The simulation is chaotic in contact: an f32 rounding of a_eq (the policy interface) grows
//! into millimetres after about a second of sliding, so outcomes are compared by count, and
//! trajectories over the first 0.5 s after the switch only.
//!
//! `TACDIFF_REPLAY_SEEDS` sets the number of seeds (default 5). Run with `--nocapture` for the
//! figures.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn tacdiff(args: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_tacdiff"))
        .args(args)
        .current_dir(root())
        .env_remove("TACDIFF_PLUGIN_PATH")
        .env("CI", "1")
        .output()
        .expect("tacdiff runs");
    assert!(
        out.status.success(),
        "tacdiff {args:?} failed: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tacdiff-replay-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

fn seeds() -> u64 {
    std::env::var("TACDIFF_REPLAY_SEEDS").ok().and_then(|s| s.parse().ok()).unwrap_or(5)
}

/// The analysis of doc/imitation.md (`doc/examples/fit_equivalent_action.py`) runs on a
/// collected dataset and prints a fit per input set (skipped without the project's venv).
fn fit_runs_on(demos: &Path) {
    let python = root().join(".runtime/py/venv/bin/python");
    if !python.is_file() {
        eprintln!("skipping the a_eq fit: {} not found (run .ci/setup)", python.display());
        return;
    }
    let script = root().join("doc/examples/fit_equivalent_action.py");
    let out = std::process::Command::new(&python)
        .arg(&script)
        .arg(demos)
        .args(["3", "1"])
        .output()
        .expect("python");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}\n{}", text, String::from_utf8_lossy(&out.stderr));
    for set in ["paper's 36: R^2", "no f_in + pose: R^2", "no f_in + pose + time/phase: R^2"] {
        assert!(text.contains(set), "no `{set}` in:\n{text}");
    }
}

/// A trace's TCP positions [m] and primitive labels, by tick.
fn trace(path: &Path) -> (Vec<[f64; 3]>, Vec<String>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let at = |n: &str| header.iter().position(|h| *h == n).unwrap_or_else(|| panic!("no column {n}"));
    let (x, y, z, p) = (at("x_m"), at("y_m"), at("z_m"), at("primitive"));
    let mut pos = Vec::new();
    let mut prim = Vec::new();
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        let v = |i: usize| f[i].parse::<f64>().expect("number");
        pos.push([v(x), v(y), v(z)]);
        prim.push(f[p].to_string());
    }
    (pos, prim)
}

/// The paper's tree with the released script's K_p, written into `dir`.
fn policy_tree(dir: &Path) -> PathBuf {
    let body = format!(
        "name: diffusion-insertion-released-kp\nroot:\n  sequence:\n    - subtree: {}\n    - action:\n        \
         primitive: policy_insert\n        params: {{depth_m: 0.02, stiffness: [500, 500, 800, 100, 100, 100]}}\n",
        root().join("trees/approach-contact.yaml").display()
    );
    let p = dir.join("policy-tree.yaml");
    std::fs::write(&p, body).expect("write tree");
    p
}

/// A replay task for `column` beside `dir`, through `tree`.
fn replay_task(dir: &Path, tree: &Path, dataset: &Path, column: &str) -> PathBuf {
    let trees = root().join("trees");
    let body = format!(
        "name: cuboid-replay-{column}\n\
         driver:\n  plugin: mujoco\n\
         object: {}\n\
         hole:\n  position_m: [0.5, 0.0, 0.1]\n\
         tree: {}\n\
         policy:\n  backend: replay\n  rate_hz: 1000\n  params:\n    dataset: {}\n    action: {column}\n    rate_hz: 1000\n    hold_last: true\n\
         filter:\n  plugin: hold\n\
         success:\n  depth_m: 0.02\n\
         time_limit_s: 15\n",
        trees.join("objects/cuboid.yaml").display(),
        tree.display(),
        dataset.display()
    );
    let p = dir.join(format!("replay-{column}.yaml"));
    std::fs::write(&p, body).expect("write task");
    p
}

/// `n` trials from seed 0, the seeds `collect` records from (the task files' own seeds are the
/// evaluation range). A replay that runs out of frames ends its trial in an error; when every
/// trial does, `run` exits 1 saying so, and its summary is still printed.
fn run_json(task: &Path, n: u64, trace_dir: &Path) -> Value {
    let args = [
        "run",
        &task.display().to_string(),
        "--trials",
        &n.to_string(),
        "--seed",
        "0",
        "--jobs",
        "2",
        "--json",
        "--trace",
        &trace_dir.display().to_string(),
    ];
    let out = Command::new(env!("CARGO_BIN_EXE_tacdiff"))
        .args(args)
        .current_dir(root())
        .env_remove("TACDIFF_PLUGIN_PATH")
        .env("CI", "1")
        .output()
        .expect("tacdiff runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success() || (out.status.code() == Some(1) && stderr.contains("error: no trial ran: all")),
        "tacdiff {args:?} failed: {}\n{stderr}",
        String::from_utf8_lossy(&out.stdout)
    );
    serde_json::from_slice(&out.stdout).expect("json summary")
}

#[test]
fn the_equivalent_action_replays_the_expert_and_the_feed_forward_does_not() {
    let n = seeds();
    let dir = scratch("main");
    let demos = dir.join("demos");
    let expert_task = root().join("trees/tasks/cuboid-expert.yaml");
    let expert_task = expert_task.display().to_string();
    let tree = policy_tree(&dir);
    tacdiff(&[
        "collect",
        &expert_task,
        "--episodes",
        &n.to_string(),
        "--out",
        &demos.display().to_string(),
        "--jobs",
        "2",
        "--equivalent-for",
        &tree.display().to_string(),
    ]);
    // The dataset says what a_eq is for.
    let info: Value =
        serde_json::from_str(&std::fs::read_to_string(demos.join("meta/info.json")).expect("info"))
            .expect("info json");
    assert_eq!(info["tacdiff_schema_version"], 3);
    assert_eq!(info["features"]["action.equivalent"]["shape"][0], 6);
    assert_eq!(info["tacdiff_equivalent"]["primitive"], "policy_insert");
    let k: Vec<f64> = serde_json::from_value(info["tacdiff_equivalent"]["stiffness"].clone()).expect("K");
    assert_eq!(k, vec![500.0, 500.0, 800.0, 100.0, 100.0, 100.0]);
    fit_runs_on(&demos);

    let expert = run_json(&PathBuf::from(&expert_task), n, &dir.join("expert"));
    let eq = run_json(&replay_task(&dir, &tree, &demos, "equivalent"), n, &dir.join("eq"));
    let ff = run_json(&replay_task(&dir, &tree, &demos, "feed_forward"), n, &dir.join("ff"));
    let successes = |v: &Value| v["successes"].as_u64().expect("successes");
    let (se, sq, sf) = (successes(&expert), successes(&eq), successes(&ff));

    // TCP deviation from the expert over the first 0.5 s after the switch to policy_insert.
    let mut devs = Vec::new();
    for r in eq["results"].as_array().expect("results") {
        let seed = r["seed"].as_u64().expect("seed");
        let name = format!("trace-seed-{seed}.csv");
        let (pe, _) = trace(&dir.join("expert").join(&name));
        let (pq, prim) = trace(&dir.join("eq").join(&name));
        let switch = prim.iter().position(|p| p == "policy_insert").expect("policy_insert ran");
        let mut max = 0.0f64;
        for i in switch..(switch + 500).min(pq.len()).min(pe.len()) {
            let d = (0..3).map(|j| (pq[i][j] - pe[i][j]).powi(2)).sum::<f64>().sqrt();
            max = max.max(d);
        }
        devs.push(max * 1e3);
    }
    devs.sort_by(f64::total_cmp);
    let median = devs[devs.len() / 2];
    let worst = devs.last().copied().unwrap_or(0.0);
    println!(
        "{n} seeds: expert {se}/{n}, a_eq replay {sq}/{n}, feed_forward replay {sf}/{n}; \
         TCP deviation over 0.5 s after the switch: max {worst:.3e} mm, median {median:.3e} mm"
    );
    assert_eq!(se, n, "the expert itself succeeded on {se}/{n}");
    // Measured on seeds 0-19: 20/20 (max deviation 1.0e-4 mm). Without `hold_last`, 17/20: three
    // replays lag the recording by a few ticks and are still short of the depth when it ends.
    assert!(sq * 20 >= n * 19, "a_eq replay succeeded on {sq}/{n}");
    assert!(worst < 1e-3, "a_eq replay left the expert's TCP by {worst} mm within 0.5 s");
    assert!(sf * 5 <= n && sf < sq, "feed_forward replay succeeded on {sf}/{n}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn tacdiff_fails(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_tacdiff"))
        .args(args)
        .current_dir(root())
        .env_remove("TACDIFF_PLUGIN_PATH")
        .output()
        .expect("tacdiff runs");
    assert!(!out.status.success(), "tacdiff {args:?} succeeded");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn the_replay_backend_refuses_what_it_cannot_play() {
    let dir = scratch("bad");
    let demos = dir.join("demos");
    // A dataset without action.equivalent (collected without --equivalent-for).
    tacdiff(&[
        "collect",
        "trees/tasks/point-mass-expert.yaml",
        "--episodes",
        "1",
        "--out",
        &demos.display().to_string(),
    ]);
    let policy_only = dir.join("policy-only.yaml");
    std::fs::write(&policy_only, "root:\n  action: {primitive: policy_insert}\n").expect("write tree");
    let tree = root().join("trees/diffusion-insertion.yaml");
    let task = |action: &str, extra: &str, tree: &Path| {
        let body = format!(
            "driver:\n  plugin: point_mass\n  params: {{hole_width_m: 0.004, hole_depth_m: 0.03, perturbation_m: 0.001, start_height_m: 0.05}}\n\
             hole:\n  position_m: [0.5, 0.0, 0.1]\ntree: {}\n\
             policy:\n  backend: replay\n  rate_hz: 1000\n  params: {{dataset: {}, action: {action}{extra}}}\n\
             filter: {{plugin: hold}}\nsuccess:\n  depth_m: 0.02\ntime_limit_s: 10\n",
            tree.display(),
            demos.display()
        );
        let p = dir.join(format!("task-{action}-{}.yaml", extra.len()));
        std::fs::write(&p, body).expect("write task");
        p.display().to_string()
    };
    let err = tacdiff_fails(&["run", &task("equivalent", "", &tree), "--trials", "1"]);
    assert!(err.contains("no `action.equivalent` column"), "{err}");
    let err = tacdiff_fails(&["run", &task("bogus", "", &tree), "--trials", "1"]);
    assert!(err.contains("action `bogus` (equivalent or feed_forward)"), "{err}");
    // The point mass slides in during contact: its episodes hold no corner_insert frame.
    let err = tacdiff_fails(&["run", &task("feed_forward", "", &tree), "--trials", "1"]);
    assert!(err.contains("episode 0 has no frame of primitive `corner_insert`"), "{err}");
    // A seed the dataset was not recorded from: the trial ends with the reason (a tree that
    // hands over at once, so that the policy is called).
    let out = Command::new(env!("CARGO_BIN_EXE_tacdiff"))
        .args([
            "run",
            &task("feed_forward", ", from_primitive: contact", &policy_only),
            "--trials",
            "1",
            "--seed",
            "50",
            "--json",
        ])
        .current_dir(root())
        .output()
        .expect("tacdiff runs");
    let v: Value = serde_json::from_slice(&out.stdout).expect("json");
    let reason = v["results"][0]["reason"]["text"].as_str().unwrap_or_default().to_string();
    assert!(reason.contains("no episode of the dataset was recorded from seed 50"), "{reason}");
    // Past the recording's end: an error naming the frames, or with `hold_last` the last action
    // again (the trial then ends for another reason).
    let past_end = |extra: &str| {
        let out = Command::new(env!("CARGO_BIN_EXE_tacdiff"))
            .args([
                "run",
                &task("feed_forward", extra, &policy_only),
                "--trials",
                "1",
                "--seed",
                "0",
                "--json",
            ])
            .current_dir(root())
            .output()
            .expect("tacdiff runs");
        let v: Value = serde_json::from_slice(&out.stdout).expect("json");
        v["results"][0]["reason"]["text"].as_str().unwrap_or_default().to_string()
    };
    let reason = past_end(", from_primitive: contact");
    assert!(reason.contains("frames after the hand-over; call"), "{reason}");
    let reason = past_end(", from_primitive: contact, hold_last: true");
    assert!(!reason.contains("frames after the hand-over") && !reason.is_empty(), "{reason}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_disturbed_collection_says_so_and_is_not_continued_with_another() {
    let dir = scratch("disturbed");
    let demos = dir.join("demos").display().to_string();
    let collect = |amplitudes: &str| {
        Command::new(env!("CARGO_BIN_EXE_tacdiff"))
            .args(["collect", "trees/tasks/point-mass-expert.yaml", "--episodes", "1", "--out", &demos])
            .args(["--disturb", amplitudes, "--disturb-period", "0.1"])
            .current_dir(root())
            .env_remove("TACDIFF_PLUGIN_PATH")
            .output()
            .expect("tacdiff runs")
    };
    let out = collect("1,1,1,0.1,0.1,0.1");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let info: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("demos/meta/info.json")).expect("info"))
            .expect("info json");
    assert_eq!(info["tacdiff_disturbance"]["amplitude"][3], 0.1);
    assert_eq!(info["tacdiff_disturbance"]["period_s"], 0.1);
    assert_eq!(info["tacdiff_disturbance"]["skip"][0], "approach");
    let out = collect("2,2,2,0.1,0.1,0.1");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "continued with another disturbance");
    assert!(
        err.contains("disturbance [1.0, 1.0, 1.0, 0.1, 0.1, 0.1] every 0.1 s, now disturbance [2.0"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
