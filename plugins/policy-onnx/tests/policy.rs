//! The `onnx` backend against the reference sampler. Skips, saying why, when the ONNX Runtime
//! library is absent (scripts/setup-onnxruntime.sh installs it; ORT_DYLIB_PATH overrides).

use std::collections::BTreeMap;
use std::path::PathBuf;
use tacdiff_core::params::{ParamValue, Params};
use tacdiff_core::policy::PolicyFactory;
use tacdiff_diffusion_model::export::export_sampler;
use tacdiff_diffusion_model::noise::{fill_standard_normal, noise_rng};
use tacdiff_diffusion_model::{Model, ModelConfig, Schedule};
use tacdiff_policy_onnx::{OnnxFactory, OnnxOptions, OnnxPolicy, find_library};

fn library() -> bool {
    match find_library(None) {
        Ok(p) => {
            eprintln!("ONNX Runtime library: {}", p.display());
            true
        }
        Err(e) => {
            eprintln!("skipping: {e}");
            false
        }
    }
}

fn tmp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tacdiff-policy-onnx-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn observation(k: usize) -> Vec<f32> {
    const SCALE: [f32; 18] =
        [5.0, 5.0, 8.0, 0.5, 0.5, 0.2, 5.0, 5.0, 8.0, 0.5, 0.5, 0.2, 0.01, 0.01, 0.01, 0.05, 0.05, 0.05];
    (0..36).map(|i| (((i * 7 + k * 13) as f32) * 0.61).sin() * SCALE[i % 18]).collect()
}

fn rel(a: &[f32], r: &[f32]) -> f64 {
    let scale = r.iter().map(|v| v.abs() as f64).fold(0.0, f64::max).max(1e-12);
    a.iter().zip(r).map(|(x, y)| (*x as f64 - *y as f64).abs()).fold(0.0, f64::max) / scale
}

#[test]
fn onnx_policy_matches_the_reference_sampler() {
    if !library() {
        return;
    }
    let model = Model::random(&ModelConfig::df(1).expect("df1"), 21).expect("model");
    let s = Schedule::new(&model.config);
    let dir = tmp_dir("ref");
    let file = dir.join("df1.onnx");
    export_sampler(&model, &s, &file).expect("export");
    for optimise in [true, false] {
        let opts = OnnxOptions { optimise, ..OnnxOptions::default() };
        let mut mem = OnnxPolicy::from_model(&model, &opts).expect("from_model");
        let mut disk = OnnxPolicy::load(&file, &opts).expect("load .onnx");
        assert_eq!(mem.noise_len(), model.config.noise_len());
        let mut rng = noise_rng(9);
        let mut worst: f64 = 0.0;
        for k in 0..8 {
            let obs = observation(k);
            let mut noise = vec![0.0f32; model.config.noise_len()];
            fill_standard_normal(&mut rng, &mut noise);
            let r = model.sample(&s, &obs, &noise, None).expect("sample");
            let a = mem.act_with_noise(&obs, &noise).expect("act");
            let b = disk.act_with_noise(&obs, &noise).expect("act");
            assert_eq!(a, b);
            worst = worst.max(rel(&a, &r));
        }
        eprintln!("DF1 via ort (optimise = {optimise}): max rel diff vs Rust reference {worst:.3e}");
        assert!(worst < 1e-5, "{worst}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn factory_builds_seeded_reproducible_policies() {
    if !library() {
        return;
    }
    let f = OnnxFactory;
    assert_eq!(f.name(), "onnx");
    let model = Model::random(&ModelConfig::df(1).expect("df1"), 22).expect("model");
    let dir = tmp_dir("factory");
    let path = dir.join("df1.safetensors");
    model.save(&path).expect("save");
    let mut values = BTreeMap::new();
    values.insert("model".to_string(), ParamValue::Text(path.display().to_string()));
    values.insert("seed".to_string(), ParamValue::Integer(5));
    let mut params = Params::from_map(values);
    params.fill_defaults(f.params());
    let mut p = f.create(&params).expect("create");
    let obs: [f32; 36] = observation(1).try_into().expect("36");
    let a = p.act(&obs).expect("act");
    let b = p.act(&obs).expect("act");
    p.reset(5);
    let c = p.act(&obs).expect("act");
    assert_eq!(a, c, "reset(seed) reproduces the first action");
    assert_ne!(a, b, "fresh noise per action");
    // Same noise as the reference sampler: seed 5, the first buffer.
    let mut noise = vec![0.0f32; model.config.noise_len()];
    fill_standard_normal(&mut noise_rng(5), &mut noise);
    let r = model.sample(&Schedule::new(&model.config), &obs, &noise, None).expect("sample");
    let d = rel(&a, &r);
    eprintln!("factory (seed 5): rel diff vs reference {d:.3e}, action {a:?}");
    assert!(d < 1e-5);
    // Missing model parameter is a parameter error.
    assert!(f.create(&Params::defaults(f.params())).is_err());
    std::fs::remove_dir_all(&dir).ok();
}

/// ort binds one library per process; asking for another one afterwards is an error that names
/// both, not a silent use of the first.
#[test]
fn a_second_library_in_one_process_is_refused_by_name() {
    if !library() {
        return;
    }
    let (loaded, _) = tacdiff_policy_onnx::environment(None).expect("the default library loads");
    let same = tacdiff_policy_onnx::environment(Some(&loaded)).expect("the same library again");
    assert_eq!(same.0, loaded);
    let other = PathBuf::from("/opt/elsewhere/libonnxruntime.so.1.31.1");
    let err = match tacdiff_policy_onnx::environment(Some(&other)) {
        Ok(_) => panic!("a second library was accepted"),
        Err(e) => e.to_string(),
    };
    assert!(err.contains("already loaded") && err.contains("/opt/elsewhere"), "{err}");
    assert!(err.contains(&loaded.display().to_string()), "{err}");
}
