//! The `tacdiff` binary end to end: the bad-input corpus, shipped files, run summaries, overrides,
//! graphs, and the generated reference.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::{tacdiff, text};

#[test]
fn every_bad_input_file_gets_its_expected_error_line() {
    let dir = "tests/bad-input";
    let mut files: Vec<PathBuf> = std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(dir))
        .expect("corpus folder")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let n = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            (n.starts_with("task-") || n.starts_with("tree-")) && n.ends_with(".yaml")
        })
        .collect();
    files.sort();
    assert!(files.len() >= 30, "only {} bad-input files", files.len());
    let mut failures = Vec::new();
    for f in &files {
        let name = f.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        let rel = format!("{dir}/{name}");
        let content = std::fs::read_to_string(f).expect("read corpus file");
        let expected = content
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("# expect: "))
            .unwrap_or_else(|| panic!("{rel}: first line must be `# expect: ...`"))
            .replace("{dir}", dir);
        let out = tacdiff(&["validate", &rel]);
        let stderr = text(&out.stderr);
        let first = stderr.lines().next().unwrap_or_default();
        if out.status.code() != Some(2) || !first.starts_with(&expected) || stderr.contains("panicked") {
            failures.push(format!("{rel}\n  expected: {expected}\n  got ({:?}): {first}", out.status.code()));
        }
    }
    assert!(failures.is_empty(), "{} of {} files:\n{}", failures.len(), files.len(), failures.join("\n"));
}

#[test]
fn shipped_trees_and_tasks_validate() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for dir in ["trees", "trees/tasks"] {
        for e in std::fs::read_dir(root.join(dir)).expect("folder").flatten() {
            let p = e.path();
            if p.extension().and_then(|x| x.to_str()) == Some("yaml") {
                files.push(p.strip_prefix(root).expect("relative").display().to_string());
            }
        }
    }
    files.sort();
    let args: Vec<&str> = std::iter::once("validate").chain(files.iter().map(String::as_str)).collect();
    let out = tacdiff(&args);
    // Every diffusion task's model ships (trees/models), so a fresh clone runs all of them.
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(text(&out.stdout).lines().count(), files.len());
    let diffusion: Vec<&String> = files.iter().filter(|f| f.contains("-diffusion")).collect();
    assert_eq!(diffusion.len(), 10, "{diffusion:?}");
    for f in diffusion {
        let model = std::fs::read_to_string(root.join(f))
            .expect("task")
            .lines()
            .find_map(|l| l.trim().strip_prefix("model: ").map(str::to_string))
            .expect("a model line");
        let path = root.join(Path::new(f).parent().expect("folder")).join(&model);
        assert!(path.is_file(), "{f}: {model} is not shipped");
        assert!(path.with_file_name("model.json").is_file(), "{f}: no model.json beside {model}");
        assert!(path.with_file_name("train.json").is_file(), "{f}: no train.json beside {model}");
    }
}

#[test]
fn run_prints_a_json_summary() {
    let out =
        tacdiff(&["run", "trees/tasks/point-mass-expert.yaml", "--trials", "3", "--seed", "10", "--json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["trials"], 3);
    assert_eq!(v["successes"], 3);
    assert_eq!(v["success_rate"], 1.0);
    assert!(v["mean_time_s"].as_f64().is_some_and(|t| t > 0.1 && t < 10.0));
    let seeds: Vec<u64> =
        v["results"].as_array().expect("results").iter().filter_map(|r| r["seed"].as_u64()).collect();
    assert_eq!(seeds, [10, 11, 12]);
}

#[test]
fn set_overrides_task_fields() {
    // 50 ms is too short to approach and insert: every trial must end at the time limit.
    let out = tacdiff(&[
        "run",
        "trees/tasks/point-mass-expert.yaml",
        "--trials",
        "2",
        "--set",
        "time_limit_s=0.05",
        "--json",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["successes"], 0);
    assert_eq!(v["results"][0]["reason"]["kind"], "time_limit");
    assert!((v["results"][0]["time_s"].as_f64().unwrap_or(0.0) - 0.05).abs() < 1e-9);
}

#[test]
fn a_bad_override_is_a_located_error() {
    let out = tacdiff(&["run", "trees/tasks/point-mass-expert.yaml", "--set", "filter.params.alpha=7"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("alpha"), "{}", text(&out.stderr));
    let out = tacdiff(&["run", "trees/tasks/point-mass-expert.yaml", "--set", "hole.position_m.9=1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).starts_with("<command line>:1:1: --set hole.position_m.9=1"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn tree_draws_graphviz() {
    let out = tacdiff(&["tree", "trees/diffusion-insertion.yaml", "--dot"]);
    assert!(out.status.success());
    let dot = text(&out.stdout);
    assert!(dot.starts_with("digraph \"diffusion-insertion\""));
    assert!(dot.contains("n0 -> n1;"));
    for label in ["approach", "contact", "policy_insert"] {
        assert!(dot.contains(label), "{label} missing from\n{dot}");
    }
}

#[test]
fn plugins_json_lists_name_kind_version_source() {
    let out = tacdiff(&["plugins", "--json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["schema_version"], 1);
    let rows = v["plugins"].as_array().expect("list");
    let ds = rows.iter().find(|r| r["name"] == "ds").expect("ds listed");
    assert_eq!(ds["kind"], "filter");
    assert_eq!(ds["api_version"], 1);
    assert_eq!(ds["source"], "built-in");
    for kind in ["filter", "driver", "primitive"] {
        assert!(rows.iter().any(|r| r["kind"] == kind), "no {kind}");
    }
}

#[test]
fn the_reference_in_doc_is_what_the_code_generates() {
    let out = tacdiff(&["primitives", "--markdown"]);
    assert!(out.status.success());
    let generated = text(&out.stdout);
    let committed = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("doc/reference.md"))
        .unwrap_or_default();
    assert!(
        generated == committed,
        "doc/reference.md is stale: regenerate it with `cargo run -- primitives --markdown > doc/reference.md`"
    );
}

#[test]
fn a_policy_or_filter_the_tree_never_runs_is_warned_about() {
    let dir = std::env::temp_dir().join(format!("tacdiff-unused-policy-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let trees = Path::new(env!("CARGO_MANIFEST_DIR")).join("trees");
    let task = dir.join("task.yaml");
    std::fs::write(
        &task,
        format!(
            "driver: {{plugin: point_mass}}\nhole: {{position_m: [0.5, 0.0, 0.1]}}\ntree: {}\n\
             policy: {{backend: constant, rate_hz: 1000}}\nfilter: {{plugin: hold}}\nsuccess: {{depth_m: 0.02}}\n",
            trees.join("expert-insertion.yaml").display()
        ),
    )
    .expect("write task");
    let t = task.display().to_string();
    let out = tacdiff(&["validate", &t]);
    let err = text(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert_eq!(text(&out.stdout), format!("{t}: ok (2 warnings)\n"));
    assert!(err.contains(&format!("{t}:4:1: warning: `policy` is never used")), "{err}");
    assert!(err.contains(&format!("{t}:5:1: warning: `filter` is never used")), "{err}");
    assert!(err.contains("such as policy_insert"), "{err}");
    // `run` says so too, and still runs.
    let out = tacdiff(&["run", &t, "--trials", "1"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("`policy` is never used"), "{}", text(&out.stderr));
    // A tree that runs the policy: no warning.
    let used = dir.join("used.yaml");
    std::fs::write(
        &used,
        std::fs::read_to_string(&task)
            .expect("read")
            .replace("expert-insertion.yaml", "diffusion-insertion.yaml"),
    )
    .expect("write task");
    let u = used.display().to_string();
    let out = tacdiff(&["validate", &u]);
    assert_eq!(text(&out.stdout), format!("{u}: ok\n"), "{}", text(&out.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn validate_reports_a_missing_file() {
    let out = tacdiff(&["validate", "no/such/task.yaml"]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(text(&out.stderr).trim(), "no/such/task.yaml:1:1: no such file");
}

#[test]
fn sim_export_writes_mjcf() {
    let out = std::env::temp_dir().join(format!("tacdiff-scene-{}.xml", std::process::id()));
    let r = tacdiff(&["sim", "export", "trees/tasks/cuboid-expert.yaml", "-o", &out.display().to_string()]);
    assert!(r.status.success(), "{}", text(&r.stderr));
    let xml = std::fs::read_to_string(&out).expect("written");
    assert!(xml.contains("<mujoco") && xml.contains("</mujoco>"));
    let _ = std::fs::remove_file(out);
}

#[test]
fn sim_export_seed_writes_that_trials_hole_and_start() {
    // franka-sim cannot re-seed its hole: `--seed` writes the scene trial SEED starts from.
    let dir = std::env::temp_dir();
    let nominal = dir.join(format!("tacdiff-scene-nominal-{}.xml", std::process::id()));
    let seeded = dir.join(format!("tacdiff-scene-seeded-{}.xml", std::process::id()));
    let r =
        tacdiff(&["sim", "export", "trees/tasks/cuboid-expert.yaml", "-o", &nominal.display().to_string()]);
    assert!(r.status.success(), "{}", text(&r.stderr));
    let r = tacdiff(&[
        "sim",
        "export",
        "trees/tasks/cuboid-expert.yaml",
        "--seed",
        "100000",
        "-o",
        &seeded.display().to_string(),
    ]);
    assert!(r.status.success(), "{}", text(&r.stderr));
    let stdout = text(&r.stdout);
    let q = stdout.split("start_q [").nth(1).and_then(|s| s.split(']').next()).expect("start_q printed");
    let q: Vec<f64> = q.split(',').map(|v| v.trim().parse().expect("a number")).collect();
    assert_eq!(q.len(), 7);
    let hole = |xml: &str| {
        xml.split("<body name=\"hole\"")
            .nth(1)
            .unwrap_or_default()
            .split('>')
            .next()
            .unwrap_or_default()
            .to_string()
    };
    let (a, b) = (
        std::fs::read_to_string(&nominal).expect("written"),
        std::fs::read_to_string(&seeded).expect("written"),
    );
    assert!(b.contains("joint1") && b.contains("joint7"), "franka-sim looks for joint1..joint7");
    assert_ne!(hole(&a), hole(&b), "the seed perturbs the hole");
    let _ = std::fs::remove_file(nominal);
    let _ = std::fs::remove_file(seeded);
}

#[test]
fn model_eval_refuses_bad_input_cleanly() {
    let obs3 = "1,2,3";
    let out = tacdiff(&["model", "eval", "no-such-model.safetensors", "--obs", obs3]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("36 values"), "{}", text(&out.stderr));
    let obs = vec!["0.0"; 36].join(",");
    let out = tacdiff(&["model", "eval", "no-such-model.safetensors", "--obs", &obs]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("no-such-model"), "{}", text(&out.stderr));
    assert!(!text(&out.stderr).contains("panicked"));
}

#[test]
fn model_convert_writes_f16_weights_that_sample_like_the_f32_ones() {
    let dir = std::env::temp_dir().join(format!("tacdiff-convert-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("trees/models/cuboid-df1-pose/model.safetensors");
    let out16 = dir.join("df1-f16/model.safetensors");
    let (src_s, out_s) = (src.display().to_string(), out16.display().to_string());
    let out = tacdiff(&["model", "convert", &src_s, "--dtype", "f16", "--out", &out_s]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("F16"), "{}", text(&out.stdout));
    assert!(dir.join("df1-f16/model.json").exists());
    let (n32, n16) =
        (std::fs::metadata(&src).expect("f32").len(), std::fs::metadata(&out16).expect("f16").len());
    assert!(n16 * 100 < n32 * 52, "{n16} bytes against {n32}");
    // The same seeded samples from both files: means within the f16 rounding's effect.
    // Its layout (model.json): per observation F_ext, the twist, the pose and the clock (19).
    let one = "0,0,-8,0,0,0,0,0,0,0,0,0,0,0,0.001,0,0,0,0.5";
    let obs = format!("{one},{one}");
    let mean = |m: &str| -> Vec<f64> {
        let out = tacdiff(&["model", "eval", m, "--obs", &obs, "--samples", "200", "--json"]);
        assert!(out.status.success(), "{}", text(&out.stderr));
        let v: serde_json::Value = serde_json::from_str(&text(&out.stdout)).expect("json");
        v["mean"].as_array().expect("mean").iter().map(|x| x.as_f64().expect("number")).collect()
    };
    let (a, b) = (mean(&src_s), mean(&out_s));
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() < 0.05 * (1.0 + x.abs()), "f32 {a:?} against f16 {b:?}");
    }
    // Onto itself: refused, the file untouched.
    let out = tacdiff(&["model", "convert", &out_s, "--dtype", "f32", "--out", &out_s]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("is the model itself"), "{}", text(&out.stderr));
    assert_eq!(std::fs::metadata(&out16).expect("f16").len(), n16);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn model_eval_runs_a_released_graph_natively() {
    let released = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/reference/tacdiffusion-onnx/TacDiffusion_model_128.onnx");
    if !released.is_file() {
        eprintln!(
            "skipped: {} not found (the authors' released models are external fixtures)",
            released.display()
        );
        return;
    }
    let obs = vec!["0.1"; 36].join(",");
    let out = tacdiff(&[
        "model",
        "eval",
        &released.display().to_string(),
        "--obs",
        &obs,
        "--samples",
        "50",
        "--seed",
        "3",
        "--json",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let mean = v["mean"].as_array().expect("mean");
    let std = v["std"].as_array().expect("std");
    assert_eq!((mean.len(), std.len()), (6, 6));
    assert!(mean.iter().chain(std).all(|x| x.as_f64().is_some_and(f64::is_finite)));
    assert!(std.iter().any(|s| s.as_f64().unwrap_or(0.0) > 0.0), "sampling noise must spread the actions");
}

/// A dataset the project records itself, trained on briefly: the outputs are all written, the
/// validation loss falls, and the three backends give the same actions for the same seed.
#[test]
fn train_writes_a_model_that_every_backend_samples_alike() {
    let dir = std::env::temp_dir().join(format!("tacdiff-train-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (data, model) = (dir.join("demos"), dir.join("model"));
    let (data_s, model_s) = (data.display().to_string(), model.display().to_string());
    let out =
        tacdiff(&["collect", "trees/tasks/point-mass-expert.yaml", "--episodes", "3", "--out", &data_s]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let out = tacdiff(&[
        "train",
        "--data",
        &data_s,
        "--neurons",
        "32",
        "--epochs",
        "10",
        "--batch",
        "128",
        "--out",
        &model_s,
        "--threads",
        "1",
        "--seed",
        "1",
        "--skip-primitives",
        "approach",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    for f in [
        "model.safetensors",
        "model.json",
        "model.onnx",
        "model-step.onnx",
        "loss.csv",
        "loss.png",
        "train.json",
    ] {
        assert!(model.join(f).is_file(), "{f} missing");
    }
    let csv = std::fs::read_to_string(model.join("loss.csv")).expect("loss.csv");
    assert_eq!(csv.lines().count(), 11, "{csv}");
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(model.join("train.json")).expect("train.json")).expect("json");
    let (first, last) = (summary["first_val_loss"].as_f64(), summary["last_val_loss"].as_f64());
    assert!(matches!((first, last), (Some(f), Some(l)) if l < f), "validation loss {first:?} -> {last:?}");
    assert_eq!(summary["parameters"].as_u64(), Some(2 * 32 * 32 + 541 * 32 + 53040));

    let weights = model.join("model.safetensors").display().to_string();
    let obs = vec!["-8.0"; 36].join(",");
    let mut means = Vec::new();
    for backend in ["native", "torch", "onnx"] {
        let out = tacdiff(&[
            "model",
            "eval",
            &weights,
            "--obs",
            &obs,
            "--samples",
            "20",
            "--seed",
            "3",
            "--backend",
            backend,
            "--json",
        ]);
        if backend == "onnx" && text(&out.stderr).contains("ONNX Runtime is unavailable") {
            eprintln!("skipped the onnx backend: {}", text(&out.stderr));
            continue;
        }
        assert!(out.status.success(), "{backend}: {}", text(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
        let mean: Vec<f64> = v["mean"].as_array().expect("mean").iter().filter_map(|x| x.as_f64()).collect();
        assert_eq!(mean.len(), 6);
        means.push((backend, mean));
    }
    for (b, m) in &means[1..] {
        for (x, y) in m.iter().zip(&means[0].1) {
            assert!((x - y).abs() <= 1e-4 * y.abs().max(1e-2), "{b} {m:?} vs native {:?}", means[0].1);
        }
    }
    // A phase filter that matches nothing leaves nothing to train on: a clear error.
    let out = tacdiff(&["train", "--data", &data_s, "--out", &model_s, "--phases", "no-such-phase"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("0 samples"), "{}", text(&out.stderr));
    // Fine-tuning from the model on the dataset given twice, on the first 0.2 s of each episode.
    let samples = |m: &Path| -> u64 {
        let v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(m.join("train.json")).expect("train.json")).expect("json");
        v["samples"].as_u64().expect("samples")
    };
    let short = |out_dir: &Path, data: &[&str], extra: &[&str]| {
        let out_s = out_dir.display().to_string();
        let mut args = vec!["train", "--epochs", "1", "--batch", "128", "--threads", "1"];
        for d in data {
            args.extend(["--data", d]);
        }
        args.extend(["--skip-primitives", "approach", "--out", &out_s]);
        args.extend(extra);
        tacdiff(&args)
    };
    let (once, twice) = (dir.join("once"), dir.join("twice"));
    let out = short(&once, &[&data_s], &["--neurons", "32", "--window-s", "0.2"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let out =
        short(&twice, &[&data_s, &data_s], &["--neurons", "32", "--window-s", "0.2", "--init", &weights]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let (full, windowed) = (samples(&model), samples(&once));
    assert!(windowed > 0 && windowed <= 3 * 200 && windowed < full, "{windowed} of {full} samples");
    assert_eq!(samples(&twice), 2 * windowed);
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(twice.join("train.json")).expect("train.json")).expect("json");
    assert_eq!(v["init"].as_str(), Some(weights.as_str()));
    assert_eq!(v["data"].as_array().map(Vec::len), Some(2));
    // A start that the layout flags do not describe is refused.
    let out = short(&dir.join("wide"), &[&data_s], &["--init", &weights, "--neurons", "64"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("--init"), "{}", text(&out.stderr));
    // The clock's knots: 6 more values per observation, in model.json and train.json; the
    // trained model samples from an input of that width.
    let knots = dir.join("knots");
    let out = short(
        &knots,
        &[&data_s],
        &["--neurons", "32", "--clock", "--clock-max", "0.5", "--clock-knots", "6"],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let config: serde_json::Value =
        serde_json::from_slice(&std::fs::read(knots.join("model.json")).expect("model.json")).expect("json");
    assert_eq!((config["clock_knots"].as_u64(), config["obs_dim"].as_u64()), (Some(6), Some(18 + 1 + 6)));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(knots.join("train.json")).expect("train.json")).expect("json");
    assert_eq!(v["clock_knots"].as_u64(), Some(6));
    let knots_weights = knots.join("model.safetensors").display().to_string();
    let out =
        tacdiff(&["model", "eval", &knots_weights, "--obs", &vec!["0.1"; 50].join(","), "--samples", "3"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    // Knots need the clock's limit, and at least two of them.
    let out = short(&dir.join("no-limit"), &[&data_s], &["--clock", "--clock-knots", "6"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    let out =
        short(&dir.join("one-knot"), &[&data_s], &["--clock", "--clock-max", "0.5", "--clock-knots", "1"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("clock_knots = 1"), "{}", text(&out.stderr));
    let png = dir.join("denoise.png");
    let out =
        tacdiff(&["model", "plot-denoise", &weights, "--samples", "3", "-o", &png.display().to_string()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(std::fs::metadata(&png).map(|m| m.len()).unwrap_or(0) > 10_000);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn train_refuses_a_missing_dataset_and_a_bad_width() {
    let out = tacdiff(&["train", "--data", "no-such-dataset", "--out", "unused-model-dir"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("no-such-dataset"), "{}", text(&out.stderr));
    let out = tacdiff(&["train", "--data", "no-such-dataset", "--neurons", "0", "--out", "unused-model-dir"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("--neurons 0"), "{}", text(&out.stderr));
    assert!(!Path::new("unused-model-dir").exists());
}

#[test]
fn validate_does_not_open_plugin_libraries_unless_asked() {
    let task = "tests/bad-input/plugin-not-a-library.yaml";
    let out = tacdiff(&["validate", task]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert_eq!(text(&out.stdout), format!("{task}: ok (2 warnings)\n"));
    // Its tree never runs the policy, so the filter is also reported as unused.
    assert_eq!(
        stderr,
        format!(
            "{task}:12:3: warning: filter plugin `low_pass`: not checked (external plugin; pass --load-plugins)\n\
             {task}:11:1: warning: `filter` is never used: no action of the tree tests/bad-input/ok-tree.yaml runs \
             the policy (such as policy_insert), so neither the policy nor its filter acts\n"
        )
    );
    // Asked to, it opens the library and reports the system's reason.
    let out = tacdiff(&["validate", "--load-plugins", task]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    let first = stderr.lines().next().unwrap_or_default();
    let prefix = format!(
        "{task}:15:5: cannot load plugin tests/bad-input/plugins/not-a-library.so: dlopen failed: tests/bad-input/plugins/not-a-library.so: "
    );
    assert!(first.starts_with(&prefix) && first.len() > prefix.len() + 3, "{first}");
    assert!(stderr.contains(&format!("{task}:12:3: unknown filter plugin `low_pass`")), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn validate_runs_no_library_initialiser_without_load_plugins() {
    // A real library whose initialiser leaves a mark and aborts, on the task's list and on
    // TACDIFF_PLUGIN_PATH: validate must not run it; a name only it could provide is a warning.
    let dir = std::env::temp_dir().join(format!("tacdiff-validate-init-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("path")).expect("temp dir");
    let mark = dir.join("initialiser-ran");
    let c = dir.join("boom.c");
    std::fs::write(
        &c,
        format!(
            "#include <stdio.h>\n#include <stdlib.h>\n__attribute__((constructor)) static void boom(void) {{\n  FILE *f = fopen(\"{}\", \"w\"); if (f) fclose(f);\n  abort();\n}}\n",
            mark.display()
        ),
    )
    .expect("write C");
    let lib = dir.join(format!("libboom.{}", std::env::consts::DLL_EXTENSION));
    let built = Command::new("cc").args(["-shared", "-fPIC", "-o"]).arg(&lib).arg(&c).status();
    if !built.is_ok_and(|s| s.success()) {
        eprintln!("skipped: no C compiler");
        return;
    }
    std::fs::copy(&lib, dir.join("path").join(lib.file_name().expect("name"))).expect("copy");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tree = root.join("tests/bad-input/ok-tree.yaml");
    let task = dir.join("task.yaml");
    std::fs::write(
        &task,
        format!(
            "driver:\n  plugin: point_mass\nhole:\n  position_m: [0.5, 0.0, 0.1]\ntree: {}\nsuccess:\n  depth_m: 0.02\npolicy:\n  backend: boom_policy\nplugins:\n  - {}\n",
            tree.display(),
            lib.display()
        ),
    )
    .expect("write task");
    let out = Command::new(env!("CARGO_BIN_EXE_tacdiff"))
        .arg("validate")
        .arg(&task)
        .env("TACDIFF_PLUGIN_PATH", dir.join("path"))
        .output()
        .expect("tacdiff runs");
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(!mark.exists(), "validate ran a library initialiser");
    assert!(stderr.contains(":9:3: warning: policy plugin `boom_policy`: not checked"), "{stderr}");
    // Without any library to come from, the same name is an error.
    std::fs::write(
        &task,
        std::fs::read_to_string(&task).expect("read").replace("plugins:\n", "plugins: []\n#"),
    )
    .expect("rewrite");
    let out = tacdiff(&["validate", &task.display().to_string()]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains(":9:3: unknown policy plugin `boom_policy`"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(unix)]
#[test]
fn ctrl_c_stops_the_trial_in_progress_and_runs_no_more() {
    let child = Command::new(env!("CARGO_BIN_EXE_tacdiff"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["run", "trees/tasks/point-mass-expert.yaml", "--trials", "1000"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("tacdiff runs");
    std::thread::sleep(std::time::Duration::from_secs(2));
    let pid = libc::pid_t::try_from(child.id()).expect("a pid");
    // SAFETY: kill(2) on the child this test started.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGINT) }, 0);
    let out = child.wait_with_output().expect("tacdiff ends");
    let stdout = text(&out.stdout);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stdout}\n{stderr}");
    let done = stdout.lines().filter(|l| l.trim_start().starts_with("seed ")).count();
    assert!(done > 0 && done < 1000, "{done} trials reported");
    assert!(stderr.contains(&format!("stopped on request after {done} of 1000 trials")), "{stderr}");
    // The trial the signal met ended through the defined stop.
    assert!(stdout.contains("fault: stopped on request"), "{stdout}");
}
