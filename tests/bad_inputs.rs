//! Bounded inputs at the command line: limits on trees, files and numbers, broken pipes and
//! output paths, each a clear error (or a quiet end) instead of a panic, a hang or lost work.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{tacdiff, text};

fn scratch(name: &str) -> PathBuf {
    common::scratch("bad-inputs", name)
}

const TASK: &str = "trees/tasks/point-mass-expert.yaml";

/// A task on the point-mass driver whose tree is `t0.yaml` in `dir`, and a chain of `n` tree
/// files, each including the next.
fn chain_task(dir: &Path, n: usize) -> String {
    for i in 0..n {
        let t = if i + 1 == n {
            "root:\n  action: {primitive: contact}\n".to_string()
        } else {
            format!("root:\n  sequence:\n    - subtree: t{}.yaml\n", i + 1)
        };
        std::fs::write(dir.join(format!("t{i}.yaml")), t).expect("write");
    }
    let task = dir.join("task.yaml");
    std::fs::write(
        &task,
        "driver:\n  plugin: point_mass\nhole:\n  position_m: [0.5, 0.0, 0.1]\ntree: t0.yaml\nsuccess:\n  depth_m: 0.02\ntime_limit_s: 0.01\n",
    )
    .expect("write");
    task.display().to_string()
}

fn assert_clean_failure(out: &Output, code: i32, needle: &str) {
    let e = text(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "{e}");
    assert!(e.contains(needle), "expected `{needle}` in:\n{e}");
    assert!(!e.contains("panicked") && !e.contains("overflow"), "{e}");
}

#[test]
fn long_subtree_chains_are_refused_not_overflowing_the_stack() {
    let dir = scratch("chain");
    let task = chain_task(&dir, 1000);
    assert_clean_failure(&tacdiff(&["run", &task]), 2, "subtrees nest more than 32 files deep");
    let dir3 = scratch("chain3000");
    let task3 = chain_task(&dir3, 3000);
    assert_clean_failure(&tacdiff(&["validate", &task3]), 2, "subtrees nest more than 32 files deep");
    // 32 levels are fine, and run.
    let ok = scratch("chain33");
    let task = chain_task(&ok, 33);
    let out = tacdiff(&["run", &task]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    for d in [dir, dir3, ok] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn a_subtree_naming_another_file_does_not_print_its_contents() {
    let dir = scratch("contents");
    let secret = "password: hunter2-very-secret-and-long-enough-to-count\nmore: lines of a private file\n";
    std::fs::write(dir.join("private.txt"), secret).expect("write");
    std::fs::write(dir.join("plain.txt"), "this is a plain text file with a long single line of words")
        .expect("write");
    for name in ["private.txt", "plain.txt"] {
        let tree = dir.join(format!("tree-{name}.yaml"));
        std::fs::write(&tree, format!("root:\n  sequence:\n    - subtree: {name}\n")).expect("write");
        let out = tacdiff(&["validate", &tree.display().to_string()]);
        let e = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{e}");
        assert!(e.contains(name), "the file is named: {e}");
        assert!(!e.contains("hunter2") && !e.contains("plain text file"), "contents leaked: {e}");
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[cfg(unix)]
#[test]
fn a_fifo_task_or_subtree_fails_at_once() {
    let dir = scratch("fifo");
    let fifo = dir.join("pipe.yaml");
    let made = Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success());
    if !made {
        eprintln!("skipped: mkfifo unavailable");
        return;
    }
    let tree = dir.join("tree.yaml");
    std::fs::write(&tree, "root:\n  sequence:\n    - subtree: pipe.yaml\n").expect("write");
    for (args, needle) in [
        (vec!["run".to_string(), fifo.display().to_string()], "is a FIFO (named pipe), not a regular file"),
        (
            vec!["validate".to_string(), tree.display().to_string()],
            "is a FIFO (named pipe), not a regular file",
        ),
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_tacdiff"))
            .args(&args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn");
        let started = Instant::now();
        while child.try_wait().ok().flatten().is_none() {
            if started.elapsed() > Duration::from_secs(30) {
                let _ = child.kill();
                panic!("tacdiff {args:?} blocked on a FIFO");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let out = child.wait_with_output().expect("output");
        assert_clean_failure(&out, 2, needle);
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn numeric_arguments_are_checked() {
    assert_clean_failure(&tacdiff(&["bench", "inference", "--seconds", "nan"]), 2, "--seconds");
    assert_clean_failure(&tacdiff(&["bench", "inference", "--seconds=-1"]), 2, "finite number in (0, 3600]");
    for cmd in [
        vec!["run", TASK, "--jobs", "1000"],
        vec!["collect", TASK, "--episodes", "1", "--out", "unused-dataset", "--jobs", "1000"],
        vec!["optimize", TASK, "--jobs", "0"],
    ] {
        let out = tacdiff(&cmd);
        assert_clean_failure(&out, 2, "--jobs");
        assert!(text(&out.stderr).contains("1..=64"), "{}", text(&out.stderr));
    }
    assert!(!Path::new(env!("CARGO_MANIFEST_DIR")).join("unused-dataset").exists());
    let collect = ["collect", TASK, "--episodes", "1", "--out", "unused-dataset"];
    for (extra, needle) in [
        (vec!["--disturb", "1,2"], "six amplitudes fx,fy,fz [N], tx,ty,tz [Nm] are needed, got 2"),
        (vec!["--disturb", "1,1,1,0.1,0.1,-0.1"], "must be finite and >= 0"),
        (vec!["--disturb", "1,1,1,0.1,0.1,x"], "`x`"),
        (vec!["--disturb", "1,1,1,0.1,0.1,0.1", "--disturb-period", "0"], "the period must be > 0"),
        (vec!["--disturb-period", "0.5"], "--disturb"),
    ] {
        let out = tacdiff(&[collect.as_slice(), extra.as_slice()].concat());
        assert_clean_failure(&out, 2, needle);
    }
    let out = tacdiff(
        &[collect.as_slice(), &["--disturb", "1,1,1,0.1,0.1,0.1", "--disturb-skip", "aproach"]].concat(),
    );
    assert_clean_failure(&out, 1, "--disturb-skip: no primitive `aproach`");
    assert!(!Path::new(env!("CARGO_MANIFEST_DIR")).join("unused-dataset").exists());
}

#[test]
fn task_fields_are_bounded() {
    for (set, needle) in [
        ("time_limit_s=1e5", "time_limit_s must be at most 600 s (ten minutes), got 100000"),
        ("time_limit_s=1e308", "time_limit_s must be at most 600 s"),
        ("success.depth_m=-1e308", "success.depth_m must be a depth in metres in (0, 0.5], got -1e308"),
        ("success.depth_m=0", "success.depth_m must be a depth in metres in (0, 0.5], got 0.0"),
    ] {
        assert_clean_failure(&tacdiff(&["run", TASK, "--set", set]), 2, needle);
    }
}

#[cfg(unix)]
#[test]
fn a_closed_pipe_ends_quietly() {
    use std::os::unix::process::ExitStatusExt;
    for args in [vec!["primitives"], vec!["primitives", "--markdown"], vec!["plugins", "--json"]] {
        // A pipe whose reading end is closed before the first write: every write fails.
        let (reader, writer) = std::io::pipe().expect("pipe");
        drop(reader);
        let out = Command::new(env!("CARGO_BIN_EXE_tacdiff"))
            .args(&args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdout(writer)
            .stderr(Stdio::piped())
            .output()
            .expect("tacdiff runs");
        let e = text(&out.stderr);
        assert!(e.is_empty(), "{args:?}: {e}");
        assert!(out.status.success() || out.status.signal() == Some(13), "{args:?}: {:?}", out.status);
    }
}

#[test]
fn a_model_config_too_wide_is_refused_before_allocating() {
    let dir = scratch("model");
    // A valid safetensors file with no tensors, and a config asking for a 10^6-wide network.
    let header = b"{}      ";
    let mut bytes = (header.len() as u64).to_le_bytes().to_vec();
    bytes.extend_from_slice(header);
    let weights = dir.join("model.safetensors");
    std::fs::write(&weights, bytes).expect("write");
    std::fs::write(dir.join("model.json"), "{\"hidden\": 1000000}").expect("write");
    let obs = vec!["0"; 36].join(",");
    let out = tacdiff(&["model", "eval", &weights.display().to_string(), "--obs", &obs]);
    assert_clean_failure(&out, 1, "hidden = 1000000 (must be 1..=4096)");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn output_paths_are_checked_before_the_work() {
    let dir = scratch("outputs");
    let file = dir.join("a-file");
    std::fs::write(&file, "x").expect("write");
    let f = file.display().to_string();
    // --trace naming a file: refused before any trial.
    let out = tacdiff(&["run", TASK, "--trace", &f]);
    assert_clean_failure(&out, 1, "--trace");
    assert!(text(&out.stderr).contains("exists and is not a folder"), "{}", text(&out.stderr));
    assert!(out.stdout.is_empty(), "no trial was run: {}", text(&out.stdout));
    // optimize --out into a folder that does not exist: refused before the first generation.
    let missing = dir.join("no-such-folder/best.yaml").display().to_string();
    let started = Instant::now();
    let out = tacdiff(&["optimize", TASK, "--out", &missing]);
    assert_clean_failure(&out, 1, "does not exist");
    assert!(started.elapsed() < Duration::from_secs(20));
    // collect --out naming a file, and -o naming a folder.
    assert_clean_failure(&tacdiff(&["collect", TASK, "--episodes", "1", "--out", &f]), 1, "--out");
    let d = dir.display().to_string();
    assert_clean_failure(
        &tacdiff(&["sim", "export", "trees/tasks/cuboid-expert.yaml", "-o", &d]),
        1,
        "is a folder",
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn run_reports_a_plugin_library_that_does_not_load_with_the_system_s_reason() {
    // Before, `run` dropped the load error (`let _ = registry.load(..)`) and went on.
    let out = tacdiff(&["run", "tests/bad-input/plugin-not-a-library.yaml", "--trials", "1"]);
    let err = text(&out.stderr);
    assert_ne!(out.status.code(), Some(0), "{err}");
    assert!(err.contains("not-a-library.so") && err.contains("invalid ELF header"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}
