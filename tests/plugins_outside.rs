//! The integrator's route for external plugins, outside this repository (doc/plugins.md):
//! `tacdiff-abi` is packaged with `cargo package` and filed in a local registry that replaces
//! crates.io (core/abi/scripts/local-registry.sh), and the four example crates, copied unchanged
//! into a folder outside the checkout, build offline against it (no path or `[patch]` into the
//! checkout) and load into `tacdiff`; trials on the point-mass driver run the copied policy and
//! filter, and the copied driver and primitive examples run the task of doc/plugin-kinds.md.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::{root, scratch, tacdiff, text};

/// The libraries built outside, and the copied trial task that loads the filter and policy.
struct Built {
    task: PathBuf,
    filter: PathBuf,
    policy: PathBuf,
    driver: PathBuf,
    primitive: PathBuf,
    project: PathBuf,
}

fn cargo(dir: &Path) -> Command {
    let mut c = Command::new(env!("CARGO"));
    // The outer `cargo test` may point every build at one target folder; these builds keep theirs.
    c.current_dir(dir).env_remove("CARGO_TARGET_DIR").env_remove("CARGO_BUILD_TARGET_DIR");
    c
}

fn run_ok(mut c: Command, what: &str) {
    let out = c.output().unwrap_or_else(|e| panic!("{what}: cargo does not run: {e}"));
    assert!(out.status.success(), "{what} failed:\n{}", text(&out.stderr));
}

/// `core/abi/scripts/local-registry.sh`, as doc/plugins.md has an integrator run it: it packages
/// the abi and files it in a local registry at `registry`; returns the cargo configuration it
/// prints and the checksum it recorded in the registry's index.
fn local_registry(work: &Path, registry: &Path) -> (String, String) {
    let mut c = Command::new("bash");
    c.arg(root().join("core/abi/scripts/local-registry.sh")).arg(registry);
    // --allow-dirty: a developer's checkout with uncommitted changes packages what is on disk.
    c.args(["--offline", "--allow-dirty"]).current_dir(work);
    c.env("CARGO", env!("CARGO")).env("CARGO_TARGET_DIR", work.join("package-target"));
    let out = c.output().expect("bash runs");
    assert!(out.status.success(), "local-registry.sh failed:\n{}", text(&out.stderr));
    let index = std::fs::read_to_string(registry.join("index/ta/cd/tacdiff-abi")).expect("index entry");
    let cksum = index.split("\"cksum\":\"").nth(1).and_then(|r| r.get(..64)).expect("cksum").to_string();
    (text(&out.stdout), cksum)
}

/// Copies the files of `plugins/<name>` (its manifest, sources and trial task, as an integrator
/// would) to `dest`, leaving out build output.
fn copy_crate(name: &str, dest: &Path) {
    fn copy_dir(from: &Path, to: &Path) {
        std::fs::create_dir_all(to).expect("folder");
        for e in std::fs::read_dir(from).expect("read folder").filter_map(Result::ok) {
            let path = e.path();
            if path.is_dir() {
                copy_dir(&path, &to.join(e.file_name()));
            } else {
                std::fs::copy(&path, to.join(e.file_name())).expect("copy");
            }
        }
    }
    let from = root().join("plugins").join(name);
    std::fs::create_dir_all(dest).expect("crate folder");
    std::fs::copy(from.join("Cargo.toml"), dest.join("Cargo.toml")).expect("copy Cargo.toml");
    for sub in ["src", "trial"] {
        if from.join(sub).is_dir() {
            copy_dir(&from.join(sub), &dest.join(sub));
        }
    }
}

/// Files the packaged abi in a registry under `work`, copies both examples to `work/my-plugins`
/// and builds each there, offline.
fn build_outside(work: &Path) -> Built {
    assert!(!work.starts_with(root()), "{} lies inside the checkout", work.display());
    let (config, cksum) = local_registry(work, &work.join("registry"));
    let project = work.join("my-plugins");
    std::fs::create_dir_all(project.join(".cargo")).expect("project folder");
    std::fs::write(project.join(".cargo/config.toml"), config).expect("cargo config");
    let mut libs = Vec::new();
    for (name, lib) in [
        ("example-filter", "tacdiff_example_filter"),
        ("example-policy", "tacdiff_example_policy"),
        ("example-driver", "tacdiff_example_driver"),
        ("example-primitive", "tacdiff_example_primitive"),
    ] {
        let dir = project.join(name);
        copy_crate(name, &dir);
        let mut c = cargo(&dir);
        c.args(["build", "-q", "--offline"]);
        run_ok(c, &format!("building the copied {name} outside the repository"));
        // The lock file proves where tacdiff-abi came from: the registry (with the packaged
        // crate's checksum), not a path.
        let lock = std::fs::read_to_string(dir.join("Cargo.lock")).expect("Cargo.lock");
        let abi =
            lock.split("[[package]]").find(|p| p.contains("name = \"tacdiff-abi\"")).expect("abi locked");
        assert!(abi.contains("source = \"registry+"), "{name}: {abi}");
        assert!(abi.contains(&format!("checksum = \"{cksum}\"")), "{name}: {abi}");
        let file = format!("{}{lib}.{}", std::env::consts::DLL_PREFIX, std::env::consts::DLL_EXTENSION);
        libs.push(dir.join("target/debug").join(file));
    }
    let primitive = libs.pop().expect("primitive");
    let driver = libs.pop().expect("driver");
    let policy = libs.pop().expect("policy");
    let filter = libs.pop().expect("filter");
    Built { task: project.join("example-policy/trial/task.yaml"), filter, policy, driver, primitive, project }
}

/// `tacdiff plugins --load` lists both libraries with their kinds and files.
fn both_load(b: &Built) {
    let (f, p) = (b.filter.display().to_string(), b.policy.display().to_string());
    let out = tacdiff(&["plugins", "--json", "--load", &f, "--load", &p]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let rows = v["plugins"].as_array().expect("rows");
    for (name, kind, source) in [("low_pass", "filter", &f), ("force_tracking", "policy", &p)] {
        let row = rows.iter().find(|r| r["name"] == name).unwrap_or_else(|| panic!("{name} not listed: {v}"));
        assert_eq!((row["kind"].as_str(), row["api_version"].as_u64()), (Some(kind), Some(1)), "{row}");
        assert_eq!(row["source"].as_str(), Some(source.as_str()));
    }
}

/// The copied `trial/task.yaml` of the policy example (doc/plugins.md, section 5): one trial on the
/// point-mass driver with the copied policy and filter, its target force set to `target_force_n`.
fn trial(b: &Built, target_force_n: f64) -> serde_json::Value {
    let task = b.task.display().to_string();
    let set = format!("policy.params.target_force_n={target_force_n}");
    let out = tacdiff(&["run", &task, "--seed", "3", "--set", &set, "--json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("json")
}

/// With the task's 6 N target, the policy pushes the peg in.
fn the_policy_pushes_the_peg_in(b: &Built) {
    let v = trial(b, 6.0);
    let r = &v["results"][0];
    assert_eq!(r["success"], true, "{r}");
    assert!(r["policy_inferences"].as_u64().is_some_and(|n| n > 0), "{r}");
    // The push grew past the target force while nothing resisted it, and stayed within the
    // plugin's own bound (max_force_n = 10 N).
    let push = v["peaks"]["feed_forward"][2].as_f64().expect("peak push");
    assert!(push > 6.0 && push <= 10.0 + 1e-9, "peak feed-forward z {push} N");
}

/// With a zero target the same trial never inserts: the insertion is the policy's doing.
fn with_a_zero_target_the_peg_stays_out(b: &Built) {
    let v = trial(b, 0.0);
    let r = &v["results"][0];
    assert_eq!(r["success"], false, "{r}");
    assert_eq!(r["reason"]["kind"], "time_limit", "{r}");
    assert!(r["depth_m"].as_f64().is_some_and(|d| d < 0.0), "the peg stayed above the hole: {r}");
}

/// A target above the plugin's bound: the plugin's own message, with the task file's line.
fn a_bad_parameter_is_refused_with_the_plugins_message(b: &Built) {
    let task = b.task.display().to_string();
    let out = tacdiff(&["run", &task, "--set", "policy.params.target_force_n=30"]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("task.yaml:21:1: policy `force_tracking`"), "{stderr}");
    assert!(stderr.contains("parameter `target_force_n`: must lie in [0, 10], got 30"), "{stderr}");
}

/// The task of doc/plugin-kinds.md (doc/examples/plugin-kinds), copied beside the outside
/// builds with its `plugins:` naming them: the external driver and the external `press`
/// primitive insert.
fn the_driver_and_primitive_built_outside_insert(b: &Built) {
    let from = root().join("doc/examples/plugin-kinds");
    let task = std::fs::read_to_string(from.join("press-task.yaml")).expect("press-task.yaml");
    let mut lines: Vec<String> = Vec::new();
    let mut in_plugins = false;
    for l in task.lines() {
        if l.starts_with("plugins:") {
            in_plugins = true;
            lines.push(l.to_string());
            lines.push(format!("  - {}", b.driver.display()));
            lines.push(format!("  - {}", b.primitive.display()));
            continue;
        }
        if in_plugins && l.starts_with("  - ") {
            continue;
        }
        in_plugins = false;
        lines.push(l.to_string());
    }
    let dir = b.project.join("press");
    std::fs::create_dir_all(&dir).expect("press folder");
    std::fs::write(dir.join("press-task.yaml"), lines.join("\n") + "\n").expect("task copy");
    std::fs::copy(from.join("press-tree.yaml"), dir.join("press-tree.yaml")).expect("tree copy");
    let out = tacdiff(&["run", &dir.join("press-task.yaml").display().to_string(), "--json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let r = &v["results"][0];
    assert_eq!(r["success"], true, "{r}");
    assert!(r["depth_m"].as_f64().is_some_and(|d| d >= 0.018), "{r}");
}

/// One test, so that the build is made once and its folder removed at the end (about 20 MB).
#[test]
fn the_examples_build_outside_the_repository_against_the_packaged_abi_load_and_run() {
    let work = scratch("plugins-outside", "build");
    let built = build_outside(&work);
    both_load(&built);
    the_policy_pushes_the_peg_in(&built);
    with_a_zero_target_the_peg_stays_out(&built);
    a_bad_parameter_is_refused_with_the_plugins_message(&built);
    the_driver_and_primitive_built_outside_insert(&built);
    let _ = std::fs::remove_dir_all(&work);
}
