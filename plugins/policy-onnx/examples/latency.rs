//! Batch-1 latency of the exported sampler under ONNX Runtime, for DF1..DF3 with random weights.
//! `cargo run --release -p tacdiff-policy-onnx --example latency [-- ACTIONS]`

use std::time::Instant;
use tacdiff_diffusion_model::noise::{fill_standard_normal, noise_rng};
use tacdiff_diffusion_model::{Model, ModelConfig, Schedule};
use tacdiff_policy_onnx::{OnnxOptions, OnnxPolicy};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let actions: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(300);
    for k in 1..=3 {
        let model = Model::random(&ModelConfig::df(k)?, 100 + k as u64)?;
        let mut p = OnnxPolicy::from_model(&model, &OnnxOptions::default())?;
        let obs = [0.1f32; 36];
        let mut noise = vec![0.0f32; model.config.noise_len()];
        fill_standard_normal(&mut noise_rng(1), &mut noise);
        let reference = model.sample(&Schedule::new(&model.config), &obs, &noise, None)?;
        let got = p.act_with_noise(&obs, &noise)?;
        let scale = reference.iter().map(|v| v.abs()).fold(0.0f32, f32::max);
        let diff = got.iter().zip(&reference).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max) / scale;
        for _ in 0..20 {
            p.act_slice(&obs)?;
        }
        let mut t: Vec<f64> = (0..actions)
            .map(|_| {
                let s = Instant::now();
                let r = p.act_slice(&obs);
                let e = s.elapsed().as_secs_f64();
                r.map(|_| e)
            })
            .collect::<Result<_, _>>()?;
        t.sort_by(f64::total_cmp);
        println!(
            "DF{k} (N = {}): ORT 1 thread, exported 58-call sampler: median {:.3} ms, p10 {:.3}, p90 {:.3}; rel diff vs reference {diff:.2e}",
            model.config.hidden,
            t[t.len() / 2] * 1e3,
            t[t.len() / 10] * 1e3,
            t[t.len() * 9 / 10] * 1e3
        );
    }
    Ok(())
}
