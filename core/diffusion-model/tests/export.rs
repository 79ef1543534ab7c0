//! ONNX export (feature `onnx`): graphs written from Rust, run by Python onnxruntime
//! (scripts/onnx_run.py) and compared with the reference forward pass and sampler.
//! Skips, saying why, when the project's onnxruntime environment is absent
//! (scripts/setup-onnxruntime.sh creates it; TACDIFF_ONNX_PYTHON overrides the interpreter).
#![cfg(feature = "onnx")]

use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::Command;
use tacdiff_diffusion_model::export::{IR_VERSION, OPSET, export_sampler, export_step, sampler_graph};
use tacdiff_diffusion_model::noise::{fill_standard_normal, noise_rng};
use tacdiff_diffusion_model::{Model, ModelConfig, Schedule};

/// Relative difference the test accepts (per output vector: max |ort - rust| / max |rust|).
const TOL: f64 = 1e-5;

fn python() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("TACDIFF_ONNX_PYTHON") {
        let p = PathBuf::from(p);
        if p.is_file() {
            return Some(p);
        }
        eprintln!("skipping: TACDIFF_ONNX_PYTHON = {} is not a file", p.display());
        return None;
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let candidates = [root.join(".runtime/onnx/venv/bin/python"), root.join(".runtime/onnx/bin/python")];
    for c in &candidates {
        if c.is_file() {
            return Some(c.clone());
        }
    }
    eprintln!(
        "skipping: no onnxruntime environment ({} or {}; run core/diffusion-model/scripts/setup-onnxruntime.sh \
         or set TACDIFF_ONNX_PYTHON)",
        candidates[0].display(),
        candidates[1].display()
    );
    None
}

fn tmp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tacdiff-export-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn tensor(shape: &[usize], data: &[f32]) -> Value {
    json!({ "shape": shape, "data": data })
}

/// Runs `model` on `cases` with onnxruntime; returns (optimised, unoptimised) outputs.
fn run_ort(py: &Path, dir: &Path, model: &Path, cases: Vec<Value>) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scripts/onnx_run.py");
    let inp = dir.join("in.json");
    let out = dir.join("out.json");
    std::fs::write(&inp, json!({ "cases": cases }).to_string()).expect("write cases");
    let st = Command::new(py).arg(&script).arg(model).arg(&inp).arg(&out).status().expect("run python");
    assert!(st.success(), "onnx_run.py failed on {}", model.display());
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&out).expect("read out")).expect("json");
    eprintln!("onnxruntime {} opset {} nodes {}", v["onnxruntime"], v["opset"], v["nodes"]);
    let get = |k: &str| -> Vec<Vec<f64>> {
        v[k].as_array()
            .expect("outputs")
            .iter()
            .map(|c| c.as_array().expect("case").iter().map(|x| x.as_f64().expect("number")).collect())
            .collect()
    };
    (get("outputs"), get("outputs_unoptimised"))
}

fn rel(ort: &[f64], rust: &[f32]) -> f64 {
    assert_eq!(ort.len(), rust.len());
    let scale = rust.iter().map(|v| v.abs() as f64).fold(0.0, f64::max).max(1e-12);
    ort.iter().zip(rust).map(|(o, r)| (o - *r as f64).abs()).fold(0.0, f64::max) / scale
}

fn observation(k: usize) -> Vec<f32> {
    const SCALE: [f32; 18] =
        [5.0, 5.0, 8.0, 0.5, 0.5, 0.2, 5.0, 5.0, 8.0, 0.5, 0.5, 0.2, 0.01, 0.01, 0.01, 0.05, 0.05, 0.05];
    (0..36).map(|i| (((i * 7 + k * 13) as f32) * 0.61).sin() * SCALE[i % 18]).collect()
}

fn check_sampler(py: &Path, model: &Model, tag: &str) {
    let dir = tmp_dir(tag);
    let s = Schedule::new(&model.config);
    let path = dir.join("sampler.onnx");
    export_sampler(model, &s, &path).expect("export sampler");
    let nl = model.config.noise_len();
    let mut rng = noise_rng(7);
    let mut cases = Vec::new();
    let mut refs = Vec::new();
    for k in 0..6 {
        let obs = observation(k);
        let mut noise = vec![0.0f32; nl];
        fill_standard_normal(&mut rng, &mut noise);
        refs.push(model.sample(&s, &obs, &noise, None).expect("sample"));
        cases.push(json!({ "input": tensor(&[1, 36], &obs), "noise": tensor(&[1, nl], &noise) }));
    }
    let (opt, unopt) = run_ort(py, &dir, &path, cases);
    let worst_opt = opt.iter().zip(&refs).map(|(o, r)| rel(o, r)).fold(0.0, f64::max);
    let worst_unopt = unopt.iter().zip(&refs).map(|(o, r)| rel(o, r)).fold(0.0, f64::max);
    eprintln!(
        "{tag}: sampler ({} calls, {} bytes): max rel diff ORT vs Rust {worst_opt:.3e} (optimised), \
         {worst_unopt:.3e} (ORT_DISABLE_ALL); first action rust {:?} ort {:?}",
        s.calls(),
        std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0),
        refs[0],
        opt[0]
    );
    assert!(worst_opt < TOL && worst_unopt < TOL, "{tag}: {worst_opt} / {worst_unopt}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn exported_step_matches_the_reference_forward() {
    let Some(py) = python() else { return };
    let dir = tmp_dir("step");
    let model = Model::random(&ModelConfig::df(1).expect("df1"), 11).expect("model");
    let path = dir.join("step.onnx");
    export_step(&model, &path).expect("export step");
    let mut rng = noise_rng(3);
    let mut cases = Vec::new();
    let mut refs = Vec::new();
    for (k, t) in [1.0f32, 0.5, 0.02, 0.74, 0.3, 0.98].into_iter().enumerate() {
        let obs = observation(k);
        let mut y = vec![0.0f32; 6];
        fill_standard_normal(&mut rng, &mut y);
        refs.push(model.forward(&obs, &y, t));
        cases.push(
            json!({ "obs": tensor(&[1, 36], &obs), "y": tensor(&[1, 6], &y), "t": tensor(&[1, 1], &[t]) }),
        );
    }
    let (opt, unopt) = run_ort(&py, &dir, &path, cases);
    let w1 = opt.iter().zip(&refs).map(|(o, r)| rel(o, r)).fold(0.0, f64::max);
    let w2 = unopt.iter().zip(&refs).map(|(o, r)| rel(o, r)).fold(0.0, f64::max);
    eprintln!("DF1 step: max rel diff ORT vs Rust {w1:.3e} (optimised), {w2:.3e} (ORT_DISABLE_ALL)");
    assert!(w1 < TOL && w2 < TOL, "{w1} / {w2}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn exported_sampler_matches_the_reference_sampler_df1() {
    let Some(py) = python() else { return };
    let model = Model::random(&ModelConfig::df(1).expect("df1"), 5).expect("model");
    check_sampler(&py, &model, "DF1");
}

#[test]
fn exported_sampler_matches_with_normalisation() {
    let Some(py) = python() else { return };
    let config = ModelConfig { normalise: true, ..ModelConfig::df(1).expect("df1") };
    let model = Model::random(&config, 6).expect("model");
    check_sampler(&py, &model, "DF1-normalised");
}

#[test]
fn sampler_graph_structure() {
    let model = Model::random(&ModelConfig::df(1).expect("df1"), 1).expect("model");
    let s = Schedule::new(&model.config);
    let g = sampler_graph(&model, &s).expect("graph");
    assert_eq!(g.ir_version, IR_VERSION);
    assert_eq!(g.opset_import[0].version, OPSET);
    let graph = g.graph.as_ref().expect("graph");
    let count = |op: &str| graph.node.iter().filter(|n| n.op_type == op).count();
    // Three GELUs per call, 58 calls; one Split for the noise; weights stored once.
    assert_eq!(count("Erf"), 3 * 58);
    assert_eq!(count("BatchNormalization"), 3 * 58);
    assert_eq!(count("Split"), 1);
    let names: Vec<&str> = graph.initializer.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(names.iter().filter(|n| **n == "fc2.0.model.0.weight").count(), 1);
    let inputs: Vec<&str> = graph.input.iter().map(|i| i.name.as_str()).collect();
    assert_eq!(inputs, ["input", "noise"]);
    assert_eq!(graph.output[0].name, "output");
    // A schedule of the wrong length is refused.
    let other = Schedule::new(&ModelConfig { steps: 10, ..model.config.clone() });
    assert!(sampler_graph(&model, &other).is_err());
}
