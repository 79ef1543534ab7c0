//! `tacdiff bundle`: the bundle runs after being moved, takes its native libraries from itself
//! (not from the checkout's `.runtime/`), and names a missing library instead of failing in the
//! loader.

mod common;

use common::{root, scratch, tacdiff, text};
use std::path::Path;
use std::process::{Command, Output};

/// Runs the bundle's launcher in the repository root (for the task files), with the loader
/// reporting where each library came from.
fn launch(bundle: &Path, args: &[&str]) -> Output {
    Command::new(bundle.join("bin/tacdiff"))
        .args(args)
        .current_dir(root())
        .env("LD_DEBUG", "libs")
        .env_remove("ORT_DYLIB_PATH")
        .env_remove("LD_LIBRARY_PATH")
        .env_remove("TACDIFF_PLUGIN_PATH")
        .output()
        .expect("the launcher runs")
}

/// The paths the loader initialised, from LD_DEBUG=libs output (`calling init: PATH`).
fn initialised(stderr: &str) -> Vec<String> {
    stderr.lines().filter_map(|l| l.split("calling init: ").nth(1)).map(|p| p.trim().to_string()).collect()
}

fn from_bundle(libs: &[String], name: &str, bundle: &Path) {
    let hit: Vec<&String> = libs.iter().filter(|p| p.contains(name)).collect();
    assert!(!hit.is_empty(), "{name} was not loaded: {libs:?}");
    for p in hit {
        assert!(
            Path::new(p).starts_with(bundle),
            "{name} came from {p}, not from the bundle {}",
            bundle.display()
        );
    }
}

#[test]
fn a_moved_bundle_runs_on_its_own_libraries_and_names_a_missing_one() {
    if !root().join(".runtime/mujoco/lib").is_dir() {
        println!("skipped: no .runtime/mujoco (run .ci/setup)");
        return;
    }
    let dir = scratch("bundle", "move");
    let first = dir.join("first");
    let out = tacdiff(&["bundle", "--out", &first.display().to_string()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let manifest = std::fs::read_to_string(first.join("lib/tacdiff/MANIFEST")).expect("a manifest");
    for lib in ["libmujoco.so", "libtorch_cpu.so", "libc10.so", "libonnxruntime.so"] {
        assert!(manifest.lines().any(|l| l.starts_with(lib)), "{lib} not bundled:\n{manifest}");
    }
    // A second bundle into the same folder is refused without --force.
    let again = tacdiff(&["bundle", "--out", &first.display().to_string()]);
    assert!(!again.status.success());
    assert!(text(&again.stderr).contains("--force"), "{}", text(&again.stderr));

    // Moved: nothing in it may point at where it was made.
    let moved = dir.join("moved");
    std::fs::rename(&first, &moved).expect("move the bundle");
    let run = launch(&moved, &["run", "trees/tasks/cuboid-expert.yaml", "--trials", "1", "--json"]);
    let err = text(&run.stderr);
    assert!(run.status.success(), "{}", text(&run.stdout));
    let summary: serde_json::Value = serde_json::from_slice(&run.stdout).expect("a JSON summary");
    assert_eq!(summary["trials"], 1, "{summary}");
    let libs = initialised(&err);
    from_bundle(&libs, "libmujoco.so", &moved);
    from_bundle(&libs, "libtorch_cpu.so", &moved);
    from_bundle(&libs, "libc10.so", &moved);

    // ONNX Runtime is opened at run time: the launcher points it at the bundle's copy.
    let obs = vec!["0"; 36].join(",");
    let eval = launch(
        &moved,
        &[
            "model",
            "eval",
            "trees/models/cuboid-df1/model.safetensors",
            "--obs",
            &obs,
            "--samples",
            "2",
            "--backend",
            "onnx",
        ],
    );
    assert!(eval.status.success(), "{}", text(&eval.stderr));
    from_bundle(&initialised(&text(&eval.stderr)), "libonnxruntime.so", &moved);

    // A library gone: the launcher names it and its wheel, and the loader is never reached.
    let mujoco = std::fs::read_dir(moved.join("lib/tacdiff/native"))
        .expect("native folder")
        .filter_map(Result::ok)
        .find(|e| e.file_name().to_string_lossy().starts_with("libmujoco"))
        .expect("libmujoco in the bundle");
    std::fs::remove_file(mujoco.path()).expect("remove libmujoco");
    let broken = launch(&moved, &["--version"]);
    let err = text(&broken.stderr);
    assert_eq!(broken.status.code(), Some(127), "{err}");
    assert!(err.contains("missing native library") && err.contains("libmujoco"), "{err}");
    assert!(err.contains("mujoco==") && err.contains(".ci/setup"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
