//! `tacdiff optimize --out FILE`: the files written run as they are, from a folder outside the
//! repository.

mod common;
use common::{tacdiff, text};

#[test]
fn optimize_writes_a_task_and_tree_that_validate_and_run() {
    let dir = common::scratch("optimize", "out");
    let task = dir.join("best.yaml");
    let t = task.display().to_string();
    let out = tacdiff(&[
        "optimize",
        "trees/tasks/point-mass-expert.yaml",
        "--generations",
        "1",
        "--population",
        "2",
        "--seeds",
        "1",
        "--jobs",
        "1",
        "--out",
        &t,
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains(&format!("run it with: tacdiff run {t}")), "{}", text(&out.stdout));
    let tree = dir.join("best.tree.yaml");
    let tree_text = std::fs::read_to_string(&tree).expect("tree written");
    // The tree keeps the shipped tree's shape and names; the tuned parameters are in its action.
    let v: serde_yaml::Value = serde_yaml::from_str(&tree_text).expect("yaml");
    let action = &v["root"]["sequence"][1]["action"];
    assert_eq!(action["primitive"], "corner_insert");
    for name in ["tilt_time_s", "corner_force_n", "yaw_frequency_hz", "corner_m"] {
        assert!(action["params"].get(name).is_some(), "no `{name}` in\n{tree_text}");
    }
    // The subtree path resolves from the new folder.
    let sub = v["root"]["sequence"][0]["subtree"].as_str().expect("subtree");
    assert!(dir.join(sub).is_file(), "{sub} does not resolve from {}", dir.display());
    let out = tacdiff(&["validate", &t, &tree.display().to_string()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let out = tacdiff(&["run", &t, "--trials", "1", "--json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let run: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(run["trials"], 1);
    assert_eq!(run["task"], "point-mass-expert-tuned");
    let _ = std::fs::remove_dir_all(&dir);
}
