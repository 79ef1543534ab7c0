//! The native sampler against ONNX Runtime running the authors' released graphs.
//!
//! 1. core/diffusion-model/scripts/setup-onnxruntime.sh
//! 2. .runtime/onnx/bin/python core/diffusion-model/scripts/onnx_reference.py \
//!    ../shared/reference/tacdiffusion-onnx OUT.json
//! 3. cargo run --release -p tacdiff-policy-native --features onnx --example onnx_compare -- OUT.json
//!
//! Prints, per model: the worst relative error of the reference and native samplers against
//! the graph fed the same noise; mean and standard deviation of the action over many samples
//! (native, own seeded noise) against the graph's (its in-graph noise), as z-scores of the mean
//! difference; and native actions/s against the graph's single-thread latency.

use serde_json::Value;
use std::path::Path;
use tacdiff_diffusion_model::Schedule;
use tacdiff_diffusion_model::onnx::import;
use tacdiff_policy_native::{NativeOptions, NativePolicy, Precision, bench};

fn floats(v: &Value) -> Vec<f32> {
    v.as_array().map(|a| a.iter().filter_map(|x| x.as_f64()).map(|x| x as f32).collect()).unwrap_or_default()
}

fn rel(a: &[f32], r: &[f32]) -> f32 {
    let m = r.iter().fold(0.0f32, |m, v| m.max(v.abs())).max(1e-6);
    a.iter().zip(r).fold(0.0f32, |e, (x, y)| e.max((x - y).abs())) / m
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).ok_or("usage: onnx_compare ORT.json [seconds]")?;
    let seconds: f64 = std::env::args().nth(2).map(|s| s.parse()).transpose()?.unwrap_or(2.0);
    let j: Value = serde_json::from_str(&std::fs::read_to_string(&path)?)?;
    println!("onnxruntime {}", j["onnxruntime"]);
    let variants = [
        ("f32 1T", NativeOptions::default()),
        ("f16 1T", NativeOptions { precision: Precision::F16, ..NativeOptions::default() }),
        ("bf16 1T", NativeOptions { precision: Precision::Bf16, ..NativeOptions::default() }),
        ("int8 1T", NativeOptions { precision: Precision::Int8, ..NativeOptions::default() }),
        ("f32 2T", NativeOptions { threads: 2, ..NativeOptions::default() }),
        ("f16 2T", NativeOptions { threads: 2, precision: Precision::F16, ..NativeOptions::default() }),
    ];
    for m in j["models"].as_array().ok_or("no models")? {
        let imp = import(Path::new(m["path"].as_str().ok_or("path")?))?;
        let model = &imp.model;
        let s = Schedule::new(&model.config);
        let n = model.config.hidden;
        println!("\n== N = {n} ({} nodes, {} calls)", imp.nodes, imp.calls);
        // 1. Same noise, same action.
        let cases = m["cases"].as_array().ok_or("cases")?;
        let mut worst_ref = 0.0f32;
        let mut worst = vec![0.0f32; variants.len()];
        for c in cases {
            let (obs, noise, out) = (floats(&c["obs"]), floats(&c["noise"]), floats(&c["output"]));
            let r = model.sample(&s, &obs, &noise, None)?;
            worst_ref = worst_ref.max(rel(&r, &out));
            for (k, (_, o)) in variants.iter().enumerate() {
                let mut p = NativePolicy::from_model(model, *o)?;
                let a = p.act_with_noise(&obs, &noise)?;
                worst[k] = worst[k].max(rel(a, &out));
            }
        }
        println!("same noise, {} cases: max rel err vs ORT: reference {worst_ref:.2e}", cases.len());
        for ((name, _), w) in variants.iter().zip(&worst) {
            println!("  native {name}: {w:.2e}");
        }
        // 2. Distribution of the action for one observation.
        let d = &m["dist"];
        let samples = d["samples"].as_u64().unwrap_or(0) as usize;
        let (om, os) = (floats(&d["mean"]), floats(&d["std"]));
        let obs0 = floats(&cases[0]["obs"]);
        let mut p = NativePolicy::from_model(model, NativeOptions { seed: 7, ..NativeOptions::default() })?;
        let mut sum = [0.0f64; 6];
        let mut sq = [0.0f64; 6];
        for _ in 0..samples {
            let a = p.act_slice(&obs0)?;
            for k in 0..6 {
                sum[k] += a[k] as f64;
                sq[k] += (a[k] as f64) * (a[k] as f64);
            }
        }
        println!(
            "distribution over {samples} samples of one observation (native f32, own noise vs ORT, in-graph noise):"
        );
        println!(
            "  {:>3} {:>11} {:>11} {:>10} {:>10} {:>8}",
            "k", "mean nat", "mean ORT", "std nat", "std ORT", "z(mean)"
        );
        for k in 0..6 {
            let mean = sum[k] / samples as f64;
            let std = (sq[k] / samples as f64 - mean * mean).max(0.0).sqrt();
            let se = ((std * std + (os[k] as f64).powi(2)) / samples as f64).sqrt();
            println!(
                "  {k:>3} {mean:>11.5} {:>11.5} {std:>10.5} {:>10.5} {:>8.2}",
                om[k],
                os[k],
                (mean - om[k] as f64) / se.max(1e-12)
            );
        }
        // 3. Speed against ORT's single-thread batch-1 latency of the released graph.
        let l = &m["ort_latency"];
        let ort_rate = 1.0 / l["median"].as_f64().unwrap_or(f64::NAN);
        println!(
            "ORT (python, 1 thread, measured by the script): median {ort_rate:.0}/s (p10 {:.0}, p90 {:.0})",
            1.0 / l["p90"].as_f64().unwrap_or(f64::NAN),
            1.0 / l["p10"].as_f64().unwrap_or(f64::NAN)
        );
        for (name, o) in &variants {
            let mut p = NativePolicy::from_model(model, *o)?;
            let (med, p10, p90, _, _) = bench::time_policy(&mut p, seconds)?;
            println!(
                "  native {name}: median {med:.0}/s (p10 {p10:.0}, p90 {p90:.0}) = {:.1}x ORT",
                med / ort_rate
            );
        }
    }
    Ok(())
}
