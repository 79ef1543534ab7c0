//! The recorder on real expert runs of the point-mass driver: layout, values, resume after a
//! crash, data-file roll-over, plots, bad input, and (when `.runtime/py/venv` exists) a read-back
//! with pyarrow and pandas.
#![allow(clippy::unwrap_used)]

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tacdiff_core::plugin::{PluginSource, Registry};
use tacdiff_core::task::{LoadedTask, load_task};
use tacdiff_recorder::{
    CollectOptions, DatasetMeta, EpisodeInput, LeRobotWriter, RecorderError, collect, identity_for,
    plot_episode, read_episode, read_summary,
};

fn registry() -> Registry {
    let mut r = Registry::new();
    r.add_filter(Arc::new(tacdiff_filter_ds::DynamicSystemFilterFactory), PluginSource::BuiltIn);
    r.add_driver(Arc::new(tacdiff_driver_point_mass::PointMassFactory), PluginSource::BuiltIn);
    for f in tacdiff_skills::factories() {
        r.add_primitive(f, PluginSource::BuiltIn);
    }
    r
}

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn task() -> LoadedTask {
    let path = repo_root().join("trees/tasks/point-mass-expert.yaml");
    load_task(&path, &[], &mut registry()).unwrap()
}

/// A fresh folder under cargo's scratch space for integration tests.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("recorder-tests").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.parent().unwrap()).unwrap();
    dir
}

fn opts(episodes: u64, jobs: usize) -> CollectOptions {
    CollectOptions { episodes, jobs, ..Default::default() }
}

fn quiet(_: &tacdiff_recorder::Progress) -> ControlFlow<()> {
    ControlFlow::Continue(())
}

#[test]
fn collect_writes_the_lerobot_layout_and_the_values_of_the_trace() {
    let task = task();
    let dir = scratch("layout");
    let mut seen = Vec::new();
    let summary = collect(&task, registry, &dir, &opts(4, 2), &mut |p| {
        seen.push((p.stored, p.last.episode_index, p.successes));
        ControlFlow::Continue(())
    })
    .unwrap();
    assert_eq!(summary.totals.episodes, 4);
    assert_eq!(summary.recorded, 4);
    assert_eq!(seen.iter().map(|s| s.1).collect::<Vec<_>>(), vec![0, 1, 2, 3], "written in order");
    for f in [
        "meta/info.json",
        "meta/stats.json",
        "meta/tasks.parquet",
        "meta/episodes/chunk-000/file-000.parquet",
        "data/chunk-000/file-000.parquet",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    assert!(!dir.join(".staging").exists(), "staging removed at the end");

    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("meta/info.json")).unwrap()).unwrap();
    assert_eq!(info["codebase_version"], "v3.0");
    assert_eq!(info["fps"], 1000);
    assert!(info["fps"].is_u64());
    assert_eq!(info["total_episodes"], 4);
    assert_eq!(info["splits"]["train"], "0:4");
    assert_eq!(info["features"]["observation.state"]["shape"], serde_json::json!([18]));
    assert_eq!(info["features"]["observation.state"]["names"][6], "f_in_x");
    assert_eq!(info["features"]["observation.state"]["names"][17], "omega_z");
    assert_eq!(info["features"]["phase"]["dtype"], "string");
    assert_eq!(
        info["features"]["action"]["names"],
        serde_json::json!(["f_x", "f_y", "f_z", "tau_x", "tau_y", "tau_z"])
    );

    let s = read_summary(&dir).unwrap();
    assert_eq!(s.episodes.len(), 4);
    assert_eq!(s.tasks, vec!["point-mass-expert".to_string()]);
    let frames: u64 = s.episodes.iter().map(|e| e.length).sum();
    assert_eq!(frames, s.total_frames);
    assert_eq!(info["total_frames"], frames);

    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("meta/stats.json")).unwrap()).unwrap();
    assert_eq!(stats["observation.state"]["count"], serde_json::json!([frames]));
    assert_eq!(stats["action"]["mean"].as_array().unwrap().len(), 6);

    // The stored values are the trace's, for a rerun of the same seed.
    let mut exec = task.build_executor(&registry(), true).unwrap();
    let out = exec.run_trial(task.spec.seed + 2).unwrap();
    let trace = exec.trace();
    let ep = read_episode(&dir, 2).unwrap();
    assert_eq!(ep.seed, Some(task.spec.seed + 2));
    assert_eq!(ep.success, out.success);
    assert_eq!(ep.time_s.len(), trace.rows.len());
    for i in [0, trace.rows.len() / 2, trace.rows.len() - 1] {
        let r = &trace.rows[i];
        assert_eq!(ep.time_s[i], r.time_s as f32);
        for j in 0..18 {
            assert_eq!(ep.state[i][j], r.observation[j] as f32, "row {i} obs {j}");
        }
        for j in 0..6 {
            assert_eq!(ep.action[i][j], r.feed_forward[j] as f32, "row {i} action {j}");
        }
        assert_eq!(ep.primitive[i], trace.label(r));
        assert_eq!(ep.phase[i], trace.phase_label(r));
    }
    let s0 = &s.episodes[2];
    assert_eq!(s0.from_index, Some(s.episodes[0].length + s.episodes[1].length));
}

/// Opens a dataset writer in `dir` and appends the task's first two episodes (left open, as a
/// crash would leave it).
fn stage_two(task: &tacdiff_core::task::LoadedTask, dir: &Path) -> LeRobotWriter {
    let meta = DatasetMeta { identity: identity_for(task, None), data_file_size_mb: 100.0 };
    let mut w = LeRobotWriter::open(dir, meta).unwrap();
    let mut exec = task.build_executor(&registry(), true).unwrap();
    for k in 0..2 {
        let o = exec.run_trial(task.spec.seed + k).unwrap();
        let reason = format!("{:?}", o.reason);
        w.append_episode(&EpisodeInput {
            trace: exec.trace(),
            seed: o.seed,
            success: o.success,
            reason: &reason,
            duration_s: o.time_s,
        })
        .unwrap();
    }
    w
}

#[test]
fn a_crash_loses_only_the_episode_in_progress_and_a_rerun_resumes() {
    let task = task();
    let dir = scratch("resume");
    // Collect 3 episodes, but "crash" after writing 2: the writer is dropped without finishing,
    // and a half-written file of the third is left behind.
    {
        let _w = stage_two(&task, &dir);
        std::fs::write(dir.join(".staging/episode-000002.parquet.tmp"), b"PAR1 partial").unwrap();
        // `_w` drops here: the open data file stays a partial `.tmp`.
    }
    assert!(dir.join("data/chunk-000/file-000.parquet.tmp").is_file());
    assert!(!dir.join("data/chunk-000/file-000.parquet").exists());
    assert!(read_summary(&dir).is_err(), "no metadata yet");

    let summary = collect(&task, registry, &dir, &opts(5, 2), &mut quiet).unwrap();
    assert_eq!(summary.resume.from_staging, 2);
    assert_eq!(summary.recorded, 3);
    assert_eq!(summary.totals.episodes, 5);
    assert!(summary.resume.removed.len() >= 2, "{:?}", summary.resume.removed);
    let s = read_summary(&dir).unwrap();
    let idx: Vec<u64> = s.episodes.iter().map(|e| e.episode_index).collect();
    assert_eq!(idx, vec![0, 1, 2, 3, 4]);
    let seeds: Vec<u64> = s.episodes.iter().map(|e| e.seed.unwrap()).collect();
    assert_eq!(seeds, (0..5).map(|k| task.spec.seed + k).collect::<Vec<_>>());
    let mut next = 0;
    for e in &s.episodes {
        assert_eq!(e.from_index, Some(next));
        next += e.length;
        // Each episode reads back with its own length (one row group each, no duplicates).
        assert_eq!(read_episode(&dir, e.episode_index).unwrap().time_s.len() as u64, e.length);
    }
    assert_eq!(next, s.total_frames);

    // A finished dataset of 5, extended to 7 by a rerun, keeps its 5 and adds 2.
    let again = collect(&task, registry, &dir, &opts(7, 1), &mut quiet).unwrap();
    assert_eq!(again.resume.from_data_files, 5);
    assert_eq!(again.recorded, 2);
    let s = read_summary(&dir).unwrap();
    assert_eq!(s.episodes.iter().map(|e| e.episode_index).collect::<Vec<_>>(), (0..7).collect::<Vec<_>>());
    assert_eq!(s.data_files.len(), 1);

    // Asking for fewer than are stored records nothing and keeps them.
    let none = collect(&task, registry, &dir, &opts(3, 1), &mut quiet).unwrap();
    assert_eq!((none.recorded, none.totals.episodes), (0, 7));
}

#[test]
fn stopping_early_leaves_a_complete_dataset_and_data_files_roll_over() {
    let task = task();
    let dir = scratch("rollover");
    let small = CollectOptions { episodes: 6, jobs: 2, data_file_size_mb: 0.05, ..Default::default() };
    let stopped = collect(&task, registry, &dir, &small, &mut |p| {
        if p.stored >= 3 { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
    })
    .unwrap();
    assert!(stopped.stopped);
    assert_eq!(stopped.totals.episodes, 3);
    assert_eq!(read_summary(&dir).unwrap().episodes.len(), 3);
    let done = collect(&task, registry, &dir, &small, &mut quiet).unwrap();
    assert_eq!(done.totals.episodes, 6);
    let s = read_summary(&dir).unwrap();
    assert!(s.data_files.len() >= 3, "a 50 KiB limit gives several data files: {:?}", s.data_files);
    for p in &s.data_files {
        assert!(p.is_file(), "{}", p.display());
    }
    let last = s.episodes.last().unwrap();
    assert!(last.file_index > 0);
    assert_eq!(read_episode(&dir, last.episode_index).unwrap().time_s.len() as u64, last.length);
}

#[test]
fn plot_draws_a_png_and_bad_folders_are_clear_errors() {
    let task = task();
    let dir = scratch("plot");
    collect(&task, registry, &dir, &opts(2, 1), &mut quiet).unwrap();
    let png = Path::new(env!("CARGO_TARGET_TMPDIR")).join("recorder-tests/episode-1.png");
    plot_episode(&dir, 1, &png).unwrap();
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert!(bytes.len() > 50_000, "{} bytes", bytes.len());
    println!("plot written to {}", png.display());

    let err = plot_episode(&dir, 9, &png).unwrap_err().to_string();
    assert!(err.contains("no episode 9") && err.contains("2 episodes"), "{err}");

    let not = scratch("not-a-dataset");
    std::fs::create_dir_all(&not).unwrap();
    std::fs::write(not.join("notes.txt"), "hello").unwrap();
    let err = plot_episode(&not, 0, &png).unwrap_err();
    assert!(matches!(err, RecorderError::Invalid { .. }));
    let msg = err.to_string();
    assert!(msg.contains("not a LeRobot dataset") && msg.contains("not-a-dataset"), "{msg}");
    let meta = DatasetMeta { identity: identity_for(&task, None), data_file_size_mb: 100.0 };
    let err = LeRobotWriter::open(&not, meta).err().unwrap().to_string();
    assert!(err.contains("not a dataset folder") && err.contains("notes.txt"), "{err}");

    // Another task's settings in the same folder are refused.
    let other = load_task(
        &repo_root().join("trees/tasks/point-mass-expert.yaml"),
        &[tacdiff_core::task::Override::parse("seed=1000").unwrap()],
        &mut registry(),
    )
    .unwrap();
    let err = collect(&other, registry, &dir, &opts(3, 1), &mut quiet).unwrap_err();
    assert!(matches!(err, RecorderError::Mismatch { .. }), "{err}");
}

/// Reads a dataset back with pyarrow and pandas, when `.runtime/py/venv` exists
/// (`core/recorder/scripts/setup-pyarrow.sh` makes it).
#[test]
fn pyarrow_and_pandas_read_the_dataset() {
    let python = repo_root().join(".runtime/py/venv/bin/python");
    if !python.is_file() {
        println!(
            "skipped: {} not found; run core/recorder/scripts/setup-pyarrow.sh to create it",
            python.display()
        );
        return;
    }
    let task = task();
    let dir = scratch("pyarrow");
    collect(&task, registry, &dir, &opts(3, 2), &mut quiet).unwrap();
    // Expected values of a few rows, from the Rust side.
    let mut expected = Vec::new();
    for k in 0..3u64 {
        let ep = read_episode(&dir, k).unwrap();
        let n = ep.time_s.len();
        for i in [0, n / 3, n - 1] {
            expected.push(serde_json::json!({
                "episode": k, "frame": i,
                "timestamp": ep.time_s[i],
                "state": ep.state[i].to_vec(),
                "action": ep.action[i].to_vec(),
                "pose": ep.pose[i].to_vec(),
                "primitive": ep.primitive[i],
                "phase": ep.phase[i],
                "success": ep.success,
            }));
        }
    }
    let s = read_summary(&dir).unwrap();
    let check = serde_json::json!({
        "task": "point-mass-expert",
        "lengths": s.episodes.iter().map(|e| e.length).collect::<Vec<_>>(),
        "seeds": s.episodes.iter().map(|e| e.seed).collect::<Vec<_>>(),
        "rows": expected,
    });
    let check_file = dir.join("../pyarrow-expected.json");
    std::fs::write(&check_file, check.to_string()).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/check_dataset.py");
    let out = std::process::Command::new(&python).arg(&script).arg(&dir).arg(&check_file).output().unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    println!("{text}");
    assert!(out.status.success(), "pyarrow check failed:\n{text}");
}

#[test]
fn a_rerun_with_other_settings_after_a_crash_keeps_the_staged_episodes() {
    let task = task();
    let dir = scratch("changed-settings");
    // "Crash" after staging 2 episodes.
    drop(stage_two(&task, &dir));
    let staged = |d: &Path| std::fs::read_dir(d.join(".staging")).map(|r| r.count()).unwrap_or(0);
    assert_eq!(staged(&dir), 2);
    // The same task with a changed time limit: refused, saying what differs and what to do.
    let overrides = [tacdiff_core::task::Override::parse("time_limit_s=9").unwrap()];
    let changed =
        load_task(&repo_root().join("trees/tasks/point-mass-expert.yaml"), &overrides, &mut registry())
            .unwrap();
    let e = collect(&changed, registry, &dir, &opts(3, 1), &mut quiet).err();
    let msg = e.as_ref().map(ToString::to_string).unwrap_or_default();
    assert!(matches!(e, Some(RecorderError::Mismatch { .. })), "{msg}");
    assert!(
        msg.contains("2 staged episodes") && msg.contains("settings ") && msg.contains("--restart"),
        "{msg}"
    );
    assert_eq!(staged(&dir), 2, "the staged episodes must survive the refused rerun");
    // With the original settings the rerun continues from them.
    let s = collect(&task, registry, &dir, &opts(3, 1), &mut quiet).unwrap();
    assert_eq!((s.resume.from_staging, s.recorded, s.totals.episodes), (2, 1, 3));
    // A restart deletes the dataset (and says how many files), then the new settings record anew.
    assert!(tacdiff_recorder::remove_dataset(&dir).unwrap() >= 3);
    let s = collect(&changed, registry, &dir, &opts(2, 1), &mut quiet).unwrap();
    assert_eq!((s.resume.from_data_files, s.recorded), (0, 2));
}

/// The point-mass task collected with `action.equivalent` for the diffusion tree.
fn equivalent_dataset(
    name: &str,
    episodes: u64,
) -> (PathBuf, LoadedTask, tacdiff_recorder::EquivalentReference) {
    let task = task();
    let dir = scratch(name);
    let reference = tacdiff_recorder::equivalent_reference(
        &repo_root().join("trees/expert-policy-insertion.yaml"),
        &registry(),
        &task.spec.vars,
    )
    .unwrap();
    let options = CollectOptions { equivalent: Some(reference.clone()), ..opts(episodes, 1) };
    collect(&task, registry, &dir, &options, &mut quiet).unwrap();
    (dir, task, reference)
}

#[test]
fn the_equivalent_action_column_is_written_described_and_read_back() {
    let (dir, task, reference) = equivalent_dataset("equivalent", 2);
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("meta/info.json")).unwrap()).unwrap();
    assert_eq!(info["tacdiff_schema_version"], 3);
    assert_eq!(info["features"]["action.equivalent"]["shape"], serde_json::json!([6]));
    let eq = &info["tacdiff_equivalent"];
    assert_eq!(eq["primitive"], "policy_insert");
    assert_eq!(eq["stiffness"], serde_json::json!([500.0, 500.0, 0.0, 800.0, 800.0, 800.0]));
    // D = 2 zeta sqrt(K), zeta = 1: zero along the compliant hole axis.
    assert_eq!(eq["damping"][2], 0.0);
    assert!((eq["damping"][3].as_f64().unwrap() - 2.0 * 800f64.sqrt()).abs() < 1e-9);
    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("meta/stats.json")).unwrap()).unwrap();
    assert_eq!(stats["action.equivalent"]["mean"].as_array().unwrap().len(), 6);

    let s = read_summary(&dir).unwrap();
    assert_eq!(s.schema_version, 3);
    assert_eq!(s.equivalent.as_ref().map(|e| e.stiffness[3]), Some(800.0));
    let ep = read_episode(&dir, 1).unwrap();
    assert_eq!(ep.equivalent.len(), ep.action.len());
    // Where policy_insert's spring is far from the expert's set-point, a_eq differs from F_ff.
    let differs = ep.equivalent.iter().zip(&ep.action).filter(|(e, a)| e != a).count();
    assert!(
        differs > ep.action.len() / 2,
        "a_eq equals F_ff on {} of {} frames",
        ep.action.len() - differs,
        ep.action.len()
    );

    // a_eq is the executor's: an executor with the reference gives the same values.
    let mut exec = task.build_executor(&registry(), true).unwrap();
    let primitive = registry().primitive("policy_insert").unwrap().create(&reference.params).unwrap();
    exec.set_equivalent_reference(primitive);
    exec.run_trial(task.spec.seed + 1).unwrap();
    for (i, r) in exec.trace().rows.iter().enumerate().step_by(97) {
        let a = r.equivalent_action.unwrap().map(|x| x as f32);
        assert_eq!(ep.equivalent[i], a, "row {i}");
        // The pose column is the TCP in the nominal hole frame: its z is the depth.
        assert_eq!(ep.pose[i], r.hole_pose.map(|x| x as f32), "row {i}");
        assert!(
            (r.hole_pose[2] - r.depth_m).abs() < 1e-12,
            "row {i}: pose z {} vs depth {}",
            r.hole_pose[2],
            r.depth_m
        );
    }

    // Resuming with another reference (or none) is refused.
    let err = collect(&task, registry, &dir, &opts(3, 1), &mut quiet).unwrap_err();
    assert!(err.to_string().contains("no equivalent action"), "{err}");
}

#[test]
fn a_dataset_without_a_schema_version_reads_as_version_1_and_a_newer_one_is_refused() {
    let task = task();
    let dir = scratch("versions");
    collect(&task, registry, &dir, &opts(1, 1), &mut quiet).unwrap();
    let info_path = dir.join("meta/info.json");
    let mut info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&info_path).unwrap()).unwrap();
    assert_eq!(info["tacdiff_schema_version"], 3);
    assert_eq!(
        info["features"]["observation.pose"]["names"],
        serde_json::json!(["x", "y", "z", "rx", "ry", "rz"])
    );
    assert!(info.get("tacdiff_equivalent").is_none());
    assert!(info["features"].get("action.equivalent").is_none());
    info.as_object_mut().unwrap().remove("tacdiff_schema_version");
    std::fs::write(&info_path, info.to_string()).unwrap();
    let s = read_summary(&dir).unwrap();
    assert_eq!(s.schema_version, 1);
    assert!(s.equivalent.is_none());
    assert!(read_episode(&dir, 0).unwrap().equivalent.is_empty());
    info["tacdiff_schema_version"] = serde_json::json!(4);
    std::fs::write(&info_path, info.to_string()).unwrap();
    let err = read_summary(&dir).unwrap_err().to_string();
    assert!(err.contains("tacdiff_schema_version 4") && err.contains("newer"), "{err}");
    info["tacdiff_schema_version"] = serde_json::json!("two");
    std::fs::write(&info_path, info.to_string()).unwrap();
    let err = read_summary(&dir).unwrap_err().to_string();
    assert!(err.contains("not a positive integer"), "{err}");
}

/// The point-mass task driven by `tree` (relative to the task file), labelled by the hand-tuned
/// expert tree when `labels`: every tick's (primitive, a_eq).
fn labelled_run(tree: &str, seed: u64, labels: bool) -> Vec<(String, [f64; 6])> {
    let path = repo_root().join("trees/tasks/point-mass-expert.yaml");
    // A hole narrower than the peg's play keeps the insertion primitive running to the limit.
    let set = [
        tacdiff_core::task::Override { key: "tree".into(), value: tree.into() },
        tacdiff_core::task::Override { key: "driver.params.hole_width_m".into(), value: "0.0005".into() },
    ];
    let task = load_task(&path, &set, &mut registry()).unwrap();
    let reference = tacdiff_recorder::equivalent_reference(
        &repo_root().join("trees/expert-policy-insertion.yaml"),
        &registry(),
        &task.spec.vars,
    )
    .unwrap();
    let mut exec = task.build_executor(&registry(), true).unwrap();
    exec.set_equivalent_reference(
        registry().primitive("policy_insert").unwrap().create(&reference.params).unwrap(),
    );
    if labels {
        let spec = tacdiff_recorder::label_tree(
            &repo_root().join("trees/expert-insertion.yaml"),
            &registry(),
            &task.spec.vars,
        )
        .unwrap();
        let engine = tacdiff_core::script::ScriptEngine::new(exec.signals().clone(), Default::default());
        exec.set_label_tree(tacdiff_core::tree::TreeRuntime::build(spec.def, &registry(), &engine).unwrap());
    }
    exec.run_trial(seed).unwrap();
    let t = exec.trace();
    t.rows.iter().map(|r| (t.label(r).to_string(), r.equivalent_action.unwrap())).collect()
}

#[test]
fn a_label_tree_labels_the_states_another_tree_drives_to() {
    // Labelled by the tree that drives, the column is the plain one, value for value.
    let task = task();
    let reference = tacdiff_recorder::equivalent_reference(
        &repo_root().join("trees/expert-policy-insertion.yaml"),
        &registry(),
        &task.spec.vars,
    )
    .unwrap();
    let label = tacdiff_recorder::label_tree(
        &repo_root().join("trees/expert-insertion.yaml"),
        &registry(),
        &task.spec.vars,
    )
    .unwrap();
    let (plain, labelled) = (scratch("labels-plain"), scratch("labels-self"));
    let options = CollectOptions { equivalent: Some(reference.clone()), ..opts(2, 1) };
    collect(&task, registry, &plain, &options, &mut quiet).unwrap();
    let options = CollectOptions { label_tree: Some(label), ..options };
    collect(&task, registry, &labelled, &options, &mut quiet).unwrap();
    for e in 0..2 {
        let (a, b) = (read_episode(&plain, e).unwrap(), read_episode(&labelled, e).unwrap());
        assert_eq!(a.equivalent, b.equivalent, "episode {e}");
        assert_eq!(a.state, b.state, "episode {e}");
    }
    // The plain dataset is not continued with labels, and the message says what differs.
    let err =
        collect(&task, registry, &plain, &CollectOptions { episodes: 3, ..options.clone() }, &mut quiet)
            .unwrap_err();
    assert!(err.to_string().contains("labelled by"), "{err}");
    let s = read_summary(&labelled).unwrap();
    assert!(s.equivalent.unwrap().labels_from.unwrap().ends_with("expert-insertion.yaml"));
    assert!(read_summary(&plain).unwrap().equivalent.unwrap().labels_from.is_none());

    // Driven by the optimised expert and labelled by the hand-tuned one: the same through the
    // shared approach and contact, the label tree's own command once the insertions part.
    let seed = task.spec.seed;
    let (driven, labelled) = (
        labelled_run("../expert-insertion-tuned.yaml", seed, false),
        labelled_run("../expert-insertion-tuned.yaml", seed, true),
    );
    assert_eq!(driven.len(), labelled.len());
    let (mut shared, mut insert, mut differ) = (0, 0, 0);
    for ((p, a), (_, b)) in driven.iter().zip(&labelled) {
        if p == "approach" || p == "contact" {
            assert_eq!(a, b, "{p}");
            shared += 1;
        } else if p == "corner_insert" {
            insert += 1;
            differ += usize::from(a.iter().zip(b).any(|(x, y)| (x - y).abs() > 1e-6));
        }
    }
    let labels: std::collections::BTreeSet<&str> = driven.iter().map(|(p, _)| p.as_str()).collect();
    assert!(shared > 100 && insert > 100, "{shared} shared, {insert} insertion ticks: {labels:?}");
    assert!(differ > insert / 2, "the labels differ from the driven command on {differ} of {insert} ticks");

    // A tree that asks for the policy cannot label.
    let err = tacdiff_recorder::label_tree(
        &repo_root().join("trees/diffusion-insertion.yaml"),
        &registry(),
        &task.spec.vars,
    )
    .unwrap_err();
    assert!(err.contains("runs the policy"), "{err}");
    // Nor can a label tree stand without the column it labels.
    let options = CollectOptions {
        label_tree: Some(
            tacdiff_recorder::label_tree(
                &repo_root().join("trees/expert-insertion.yaml"),
                &registry(),
                &task.spec.vars,
            )
            .unwrap(),
        ),
        ..opts(1, 1)
    };
    let err = collect(&task, registry, &scratch("labels-alone"), &options, &mut quiet).unwrap_err();
    assert!(err.to_string().contains("--equivalent-for"), "{err}");
}
