//! `tacdiff experiment`: the shipped smoke grid's outputs, resuming after SIGKILL, shards
//! merged against the whole grid, the Slurm and indexed-Job examples run locally, bad configs.

mod common;

use common::{root, scratch, text};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_tacdiff")
}

fn experiment(args: &[&str]) -> Output {
    Command::new(bin())
        .arg("experiment")
        .args(args)
        .current_dir(root())
        .env("CI", "1")
        .env_remove("TACDIFF_PLUGIN_PATH")
        .output()
        .expect("tacdiff runs")
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        text(&o.stdout),
        text(&o.stderr)
    );
}

/// Every shipped experiment config reads, and every task and model file it names is in the
/// repository: a model renamed or removed fails here, not an hour into a grid.
#[test]
fn shipped_experiment_configs_name_files_that_exist() {
    let mut names = Vec::new();
    for e in std::fs::read_dir(root().join("trees/experiments")).expect("folder").flatten() {
        let p = e.path();
        if p.extension().and_then(|x| x.to_str()) != Some("yaml") {
            continue;
        }
        // load_config refuses a config whose task or model file is missing.
        let cfg = tacdiff_evaluation::load_config(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        names.push(cfg.name());
    }
    names.sort();
    assert_eq!(names, ["paper", "paper-demonstrator", "paper-df3", "paper-df4", "smoke"]);
}

/// A point-mass grid (milliseconds per trial): the expert, and the expert with a time limit too
/// short to finish, so both outcomes and two end reasons occur.
fn point_mass_config(dir: &Path, poses: u32) -> PathBuf {
    let task = root().join("trees/tasks/point-mass-expert.yaml");
    let cfg = format!(
        "name: point-mass\nseeds:\n  evaluation_base: 100000\n  poses: {poses}\ntrials_per_pose: 2\n\
         objects: [point-mass]\npolicies:\n  - label: pm\n    task: {t}\n  - label: pm-short\n    task: {t}\n    \
         set: [\"time_limit_s=1.5\"]\n",
        t = task.display()
    );
    let path = dir.join("config.yaml");
    std::fs::write(&path, cfg).expect("config written");
    path
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The (cell, seed, trial) keys of results.csv (the first seven columns), checked to be unique.
fn keys(csv: &str) -> BTreeSet<Vec<String>> {
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(
        &head[..12],
        [
            "policy",
            "variant",
            "rate_hz",
            "filter",
            "object",
            "seed",
            "trial",
            "success",
            "time_s",
            "depth_m",
            "end_reason",
            "config_hash"
        ]
    );
    let mut set = BTreeSet::new();
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        let k: Vec<String> = f[..7].iter().map(|x| x.to_string()).collect();
        assert!(set.insert(k.clone()), "row {k:?} appears twice");
    }
    set
}

fn is_png(p: &Path) -> bool {
    std::fs::read(p).map(|b| b.starts_with(b"\x89PNG\r\n\x1a\n") && b.len() > 1000).unwrap_or(false)
}

#[test]
fn the_smoke_grid_writes_the_report_the_results_and_the_plots() {
    let out = scratch("experiment", "smoke");
    let o = experiment(&[
        "trees/experiments/smoke.yaml",
        "--out",
        out.to_str().unwrap_or_default(),
        "--jobs",
        "2",
    ]);
    ok(&o);
    let csv = read(&out.join("results.csv"));
    // The expert on 5 objects, the expert backend in 4 cells and the shipped DF1 in 1, 2 poses x
    // 2 trials each.
    assert_eq!(keys(&csv).len(), csv.lines().count() - 1);
    assert_eq!(csv.lines().count() - 1, 5 * 4 + 4 * 4 + 4);
    assert!(
        csv.lines()
            .skip(1)
            .all(|l| l.starts_with("expert,") || l.starts_with("expert-backend,") || l.starts_with("DF1,"))
    );
    let report = read(&out.join("report.md"));
    // The paper's figures stand beside the expert's cells.
    for needle in
        ["| policy | Cuboid | Key | Cyl-S | Cyl-L | Prism | novel-object average |", "(92)", "(83.3)"]
    {
        assert!(report.contains(needle), "report lacks {needle}:\n{report}");
    }
    assert!(report.contains("Filter ablation") && report.contains("9.15"));
    assert!(report.contains("expert-backend 1000 Hz ds") && report.contains("expert-backend 100 Hz hold"));
    for png in [
        "time_boxplot.png",
        "efficiency.png",
        "filter_ablation.png",
        "success_vs_rate.png",
        "filter_effect.png",
    ] {
        assert!(is_png(&out.join(png)), "{png} missing or empty");
        assert!(report.contains(&format!("({png})")), "report does not link {png}");
    }
    // The filter figure's trial: the policy's ticks, raw and filtered wrench.
    let trial = read(&out.join("filter_trial.csv"));
    assert!(
        trial.starts_with("time_s,df_fx,") && trial.lines().count() > 100,
        "{}",
        &trial[..trial.len().min(200)]
    );
    // Every row says why it ended and where.
    for l in csv.lines().skip(1) {
        let named = l.contains("success in ")
            || l.contains("time limit ")
            || (l.contains("safety stop: ") && l.contains(" in policy_insert at "));
        assert!(named, "no end reason: {l}");
    }
}

/// A pseudo-random delay per kill, different every run (the clock's nanoseconds).
fn delays(n: usize, max_ms: u64) -> Vec<u64> {
    let mut x =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(1, |d| d.as_nanos() as u64)
            | 1;
    (0..n)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x % max_ms
        })
        .collect()
}

#[test]
fn a_run_killed_at_random_moments_resumes_to_the_same_results() {
    let dir = scratch("experiment", "kill");
    // A debug build runs a point-mass trial about a hundred times slower.
    let poses: u32 = if cfg!(debug_assertions) { 16 } else { 500 };
    let cfg = point_mass_config(&dir, poses);
    let cfg_s = cfg.to_str().unwrap_or_default();
    let whole = dir.join("whole");
    let started = std::time::Instant::now();
    ok(&experiment(&[cfg_s, "--out", whole.to_str().unwrap_or_default(), "--jobs", "2"]));
    let whole_ms = started.elapsed().as_millis() as u64;
    let reference = read(&whole.join("results.csv"));
    // Two cells x poses x 2 trials rows; the point-mass expert is deterministic, so one run a pose.
    let (rows, runs) = (2 * poses as usize * 2, 2 * poses as usize);
    assert_eq!(keys(&reference).len(), rows);

    let killed = dir.join("killed");
    // Six kills of a third of an uninterrupted run at most: together about one run, so the
    // kills fall at the start, in the middle and (sometimes) after the end.
    let ds = delays(6, (whole_ms / 3).max(20));
    for d in &ds {
        let mut child = Command::new(bin())
            .args(["experiment", cfg_s, "--out", killed.to_str().unwrap_or_default(), "--jobs", "2"])
            .current_dir(root())
            .env("CI", "1")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("spawns");
        std::thread::sleep(Duration::from_millis(*d));
        // SIGKILL on Unix: no handler runs, a write may be cut anywhere.
        let _ = child.kill();
        let _ = child.wait();
    }
    // What a kill mid-write can leave: a temporary file cut short, and a trial file whose data
    // never reached the disk.
    let trials = killed.join("trials");
    std::fs::create_dir_all(&trials).expect("trials folder");
    std::fs::write(trials.join(".tmp-4242-c0000-p000003-t000.json"), b"{\"cell\":0,\"po").expect("torn temp");
    std::fs::write(trials.join("c0001-p000007-t000.json"), b"{\"cell\":1,\"pose\":7,").expect("torn trial");
    eprintln!("uninterrupted run {whole_ms} ms");
    let o = experiment(&[cfg_s, "--out", killed.to_str().unwrap_or_default(), "--jobs", "2"]);
    ok(&o);
    assert!(text(&o.stderr).contains("removed"), "the torn files were not reported:\n{}", text(&o.stderr));
    eprintln!("killed at {ds:?} ms; the rerun: {}", text(&o.stdout).trim());
    let resumed = read(&killed.join("results.csv"));
    assert_eq!(resumed, reference, "killed at {ds:?} ms and resumed: the results differ");
    // A finished folder reruns nothing.
    let o = experiment(&[cfg_s, "--out", killed.to_str().unwrap_or_default()]);
    ok(&o);
    assert!(text(&o.stdout).contains(&format!("{runs} already stored, 0 run now")), "{}", text(&o.stdout));
}

#[test]
fn a_changed_config_is_refused_unless_restarted() {
    let dir = scratch("experiment", "restart");
    let cfg = point_mass_config(&dir, 3);
    let out = dir.join("out");
    let (c, o) = (cfg.to_str().unwrap_or_default(), out.to_str().unwrap_or_default());
    ok(&experiment(&[c, "--out", o]));
    point_mass_config(&dir, 4);
    let r = experiment(&[c, "--out", o]);
    assert_eq!(r.status.code(), Some(1));
    let err = text(&r.stderr);
    assert!(err.contains("another config") && err.contains("--restart"), "{err}");
    ok(&experiment(&[c, "--out", o, "--restart"]));
    assert_eq!(keys(&read(&out.join("results.csv"))).len(), 2 * 4 * 2);
}

#[test]
fn two_shards_merged_equal_the_whole_grid() {
    let dir = scratch("experiment", "shards");
    let cfg = point_mass_config(&dir, 7);
    let c = cfg.to_str().unwrap_or_default();
    let whole = dir.join("whole");
    ok(&experiment(&[c, "--out", whole.to_str().unwrap_or_default()]));
    let mut shards = Vec::new();
    for i in 0..2 {
        let d = dir.join(format!("shard-{i}"));
        ok(&experiment(&[
            c,
            "--out",
            d.to_str().unwrap_or_default(),
            "--shard",
            &format!("{i}/2"),
            "--jobs",
            "2",
        ]));
        let n = read(&d.join("results.csv")).lines().count() - 1;
        assert!(n > 0 && n < 28, "shard {i} holds {n} of 28 rows");
        shards.push(d);
    }
    let merged = dir.join("merged");
    let mut args = vec!["merge"];
    args.extend(shards.iter().map(|d| d.to_str().unwrap_or_default()));
    args.extend(["--out", merged.to_str().unwrap_or_default()]);
    ok(&experiment(&args));
    assert_eq!(read(&merged.join("results.csv")), read(&whole.join("results.csv")));
    assert_eq!(read(&merged.join("report.md")), read(&whole.join("report.md")));

    // A folder of another config does not merge.
    let other_dir = scratch("experiment", "shards-other");
    let other = point_mass_config(&other_dir, 2);
    let od = other_dir.join("out");
    ok(&experiment(&[other.to_str().unwrap_or_default(), "--out", od.to_str().unwrap_or_default()]));
    let r = experiment(&[
        "merge",
        shards[0].to_str().unwrap_or_default(),
        od.to_str().unwrap_or_default(),
        "--out",
        dir.join("bad-merge").to_str().unwrap_or_default(),
    ]);
    assert_eq!(r.status.code(), Some(1));
    assert!(text(&r.stderr).contains("only shards of one config merge"), "{}", text(&r.stderr));
}

fn path_with_bin() -> String {
    let dir = Path::new(bin()).parent().expect("bin folder").display().to_string();
    format!("{dir}:{}", std::env::var("PATH").unwrap_or_default())
}

fn merge_and_compare(dir: &Path, shards: &str, whole: &Path) {
    let shard_dirs: Vec<PathBuf> =
        (0..).map(|i| dir.join(shards).join(format!("shard-{i}"))).take_while(|d| d.is_dir()).collect();
    let merged = dir.join(format!("{shards}-merged"));
    let mut args = vec!["merge".to_string()];
    args.extend(shard_dirs.iter().map(|d| d.display().to_string()));
    args.extend(["--out".to_string(), merged.display().to_string()]);
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    ok(&experiment(&a));
    assert_eq!(
        read(&merged.join("results.csv")),
        read(&whole.join("results.csv")),
        "{shards}: merged != whole"
    );
}

#[test]
fn the_slurm_and_indexed_job_examples_run_their_shards_locally() {
    let dir = scratch("experiment", "schedulers");
    let cfg = point_mass_config(&dir, 5);
    let whole = dir.join("whole");
    ok(&experiment(&[cfg.to_str().unwrap_or_default(), "--out", whole.to_str().unwrap_or_default()]));

    // Slurm: the array script itself, once per array task.
    let script = root().join("doc/examples/experiment-slurm.sh");
    for i in 0..3 {
        let o = Command::new("bash")
            .arg(&script)
            .current_dir(root())
            .env("PATH", path_with_bin())
            .env("CI", "1")
            .env("CONFIG", &cfg)
            .env("OUT", dir.join("slurm"))
            .env("SLURM_ARRAY_TASK_ID", i.to_string())
            .env("SLURM_ARRAY_TASK_COUNT", "3")
            .env("SLURM_CPUS_PER_TASK", "1")
            .output()
            .expect("bash runs");
        ok(&o);
    }
    merge_and_compare(&dir, "slurm", &whole);

    // The indexed Job: its container command, with its env, once per completion index.
    let manifest: serde_yaml::Value =
        serde_yaml::from_str(&read(&root().join("doc/examples/experiment-job.yaml")))
            .expect("manifest is YAML");
    let spec = &manifest["spec"];
    assert_eq!(spec["completionMode"], "Indexed");
    let completions = spec["completions"].as_u64().expect("completions");
    let container = &spec["template"]["spec"]["containers"][0];
    let command: Vec<String> = container["command"]
        .as_sequence()
        .expect("command list")
        .iter()
        .map(|v| v.as_str().unwrap_or_default().to_string())
        .collect();
    let mut env: Vec<(String, String)> = container["env"]
        .as_sequence()
        .expect("env list")
        .iter()
        .map(|e| {
            (e["name"].as_str().unwrap_or_default().into(), e["value"].as_str().unwrap_or_default().into())
        })
        .collect();
    assert!(
        env.iter().any(|(k, v)| k == "SHARDS" && *v == completions.to_string()),
        "SHARDS must equal completions"
    );
    env.retain(|(k, _)| k != "CONFIG" && k != "OUT");
    for i in 0..completions {
        let o = Command::new(&command[0])
            .args(&command[1..])
            .current_dir(root())
            .envs(env.iter().cloned())
            .env("PATH", path_with_bin())
            .env("CI", "1")
            .env("CONFIG", &cfg)
            .env("OUT", dir.join("job"))
            .env("JOB_COMPLETION_INDEX", i.to_string())
            .output()
            .expect("the container command runs");
        ok(&o);
    }
    merge_and_compare(&dir, "job", &whole);
}

#[test]
fn bad_configs_name_the_file_line_and_column() {
    let dir = scratch("experiment", "bad");
    let bad = dir.join("bad.yaml");
    std::fs::write(
        &bad,
        "seeds:\n  evaluation_base: 5\n  poses: 2\ntrials_per_pose: 2\nobjects: [point-mass]\npolicies:\n  - label: pm\n    \
         task: missing-{object}.yaml\n    model: nope/model.safetensors\n",
    )
    .expect("written");
    let o = experiment(&[
        bad.to_str().unwrap_or_default(),
        "--out",
        dir.join("out").to_str().unwrap_or_default(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    let f = bad.display().to_string();
    for (at, what) in [
        (format!("{f}:2:3: "), "evaluation seeds must start at 100000"),
        (format!("{f}:8:5: "), "missing-point-mass.yaml (object `point-mass`) does not exist"),
        (format!("{f}:9:5: "), "nope/model.safetensors does not exist"),
    ] {
        assert!(err.lines().any(|l| l.starts_with(&at) && l.contains(what)), "no `{at}{what}` in:\n{err}");
    }
    assert!(!dir.join("out").exists(), "an invalid config must not create the output folder");

    std::fs::write(&bad, "seeds: {evaluation_base: 100000, poses: 1}\ntrials_per_pose: 1\nobject: [x]\n")
        .expect("written");
    let o = experiment(&[
        bad.to_str().unwrap_or_default(),
        "--out",
        dir.join("out").to_str().unwrap_or_default(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(err.starts_with(&format!("{f}:3:1: unknown field `object`")), "{err}");

    // An override the task refuses points at the config key that made it.
    let task = root().join("trees/tasks/point-mass-expert.yaml");
    std::fs::write(
        &bad,
        format!(
            "seeds: {{evaluation_base: 100000, poses: 1}}\ntrials_per_pose: 1\nobjects: [point-mass]\npolicies:\n  \
             - label: pm\n    task: {t}\n    model: {t}\n",
            t = task.display()
        ),
    )
    .expect("written");
    let o = experiment(&[
        bad.to_str().unwrap_or_default(),
        "--out",
        dir.join("out").to_str().unwrap_or_default(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(
        err.starts_with(&format!("{f}:7:5: --set policy.params.model="))
            && err.contains("(an override of this entry)"),
        "{err}"
    );

    let o = experiment(&["trees/experiments/smoke.yaml", "--out", "/tmp/x", "--shard", "2/2"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stderr).contains("0 <= I < N"), "{}", text(&o.stderr));
}
