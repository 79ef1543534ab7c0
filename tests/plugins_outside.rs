//! The integrator's route for external plugins, outside this repository (doc/plugins.md):
//! `tacdiff-abi` is packaged with `cargo package` and filed in a local registry that replaces
//! crates.io (core/abi/scripts/local-registry.sh), and the two example crates, copied unchanged
//! into a folder outside the checkout, build offline against it (no path or `[patch]` into the
//! checkout) and load into `tacdiff`; trials on the point-mass driver run the copied policy and
//! filter.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

mod common;
use common::{root, scratch, tacdiff, text};

/// The two libraries built outside, and the folder they were built in.
struct Built {
    dir: PathBuf,
    filter: PathBuf,
    policy: PathBuf,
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

/// Copies `plugins/<name>` (its manifest and sources, as an integrator would) to `dest`.
fn copy_crate(name: &str, dest: &Path) {
    let from = root().join("plugins").join(name);
    std::fs::create_dir_all(dest.join("src")).expect("crate folder");
    std::fs::copy(from.join("Cargo.toml"), dest.join("Cargo.toml")).expect("copy Cargo.toml");
    for e in std::fs::read_dir(from.join("src")).expect("src").filter_map(Result::ok) {
        std::fs::copy(e.path(), dest.join("src").join(e.file_name())).expect("copy source");
    }
}

fn built() -> &'static Built {
    static BUILT: OnceLock<Built> = OnceLock::new();
    BUILT.get_or_init(|| {
        let work = scratch("plugins-outside", "build");
        assert!(!work.starts_with(root()), "{} lies inside the checkout", work.display());
        let (config, cksum) = local_registry(&work, &work.join("registry"));
        let project = work.join("my-plugins");
        std::fs::create_dir_all(project.join(".cargo")).expect("project folder");
        std::fs::write(project.join(".cargo/config.toml"), config).expect("cargo config");
        let target = project.join("target");
        let mut libs = Vec::new();
        for (name, lib) in
            [("example-filter", "tacdiff_example_filter"), ("example-policy", "tacdiff_example_policy")]
        {
            let dir = project.join(name);
            copy_crate(name, &dir);
            let mut c = cargo(&dir);
            c.args(["build", "-q", "--offline", "--target-dir"]).arg(&target);
            run_ok(c, &format!("building the copied {name} outside the repository"));
            // The lock file proves where tacdiff-abi came from: the registry (with the packaged
            // crate's checksum), not a path.
            let lock = std::fs::read_to_string(dir.join("Cargo.lock")).expect("Cargo.lock");
            let abi =
                lock.split("[[package]]").find(|p| p.contains("name = \"tacdiff-abi\"")).expect("abi locked");
            assert!(abi.contains("source = \"registry+"), "{name}: {abi}");
            assert!(abi.contains(&format!("checksum = \"{cksum}\"")), "{name}: {abi}");
            let file = format!("{}{lib}.{}", std::env::consts::DLL_PREFIX, std::env::consts::DLL_EXTENSION);
            libs.push(target.join("debug").join(file));
        }
        let policy = libs.pop().expect("policy");
        let filter = libs.pop().expect("filter");
        Built { dir: work, filter, policy }
    })
}

#[test]
fn the_copied_examples_build_against_the_packaged_abi_and_load() {
    let b = built();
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

/// One trial on the point-mass driver: approach to 5 mm above the hole, then `policy_insert`
/// with the copied `force_tracking` policy through the copied `low_pass` filter. The z axis of
/// `policy_insert` has no stiffness, so only the policy's push moves the peg into the hole
/// (3 cm deep; success at 2.5 cm).
fn trial(target_force_n: f64) -> serde_json::Value {
    let b = built();
    let dir = b.dir.join(format!("trial-{target_force_n}"));
    std::fs::create_dir_all(&dir).expect("trial folder");
    std::fs::write(
        dir.join("tree.yaml"),
        "root:\n  sequence:\n    - action:\n        primitive: approach\n        params: {height_m: 0.005, speed_m_s: 0.1, \
         acceleration_m_s2: 0.5, stiffness: [1500, 1500, 1500, 100, 100, 100], damping_ratio: 2.5}\n    \
         - action: {primitive: policy_insert, params: {depth_m: 0.025, min_damping: 20}}\n",
    )
    .expect("tree");
    let task = dir.join("task.yaml");
    std::fs::write(
        &task,
        format!(
            "driver:\n  plugin: point_mass\n  params: {{hole_width_m: 0.004, hole_depth_m: 0.03, \
             perturbation_m: 0.001, start_height_m: 0.05}}\nhole:\n  position_m: [0.5, 0.0, 0.1]\n\
             plugins: [{}, {}]\ntree: tree.yaml\npolicy:\n  backend: force_tracking\n  params: \
             {{target_force_n: {target_force_n}, max_force_n: 10, rate_hz: 100}}\n  rate_hz: 100\n\
             filter:\n  plugin: low_pass\n  params: {{time_constant_s: 0.01}}\nsuccess:\n  depth_m: 0.025\n\
             time_limit_s: 1.5\ntrials: 1\n",
            b.policy.display(),
            b.filter.display()
        ),
    )
    .expect("task");
    let out = tacdiff(&["run", &task.display().to_string(), "--seed", "3", "--json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("json")
}

#[test]
fn the_copied_policy_pushes_the_peg_in_through_the_copied_filter() {
    let v = trial(6.0);
    let r = &v["results"][0];
    assert_eq!(r["success"], true, "{r}");
    assert!(r["policy_inferences"].as_u64().is_some_and(|n| n > 0), "{r}");
    // The push grew past the target force while nothing resisted it, and stayed within the
    // plugin's own bound (max_force_n = 10 N).
    let push = v["peaks"]["feed_forward"][2].as_f64().expect("peak push");
    assert!(push > 6.0 && push <= 10.0 + 1e-9, "peak feed-forward z {push} N");
}

#[test]
fn with_a_zero_target_force_the_same_trial_never_inserts() {
    let v = trial(0.0);
    let r = &v["results"][0];
    assert_eq!(r["success"], false, "{r}");
    assert_eq!(r["reason"]["kind"], "time_limit", "{r}");
    assert!(r["depth_m"].as_f64().is_some_and(|d| d < 0.0), "the peg stayed above the hole: {r}");
}
