//! Throughput benchmark: actions per second of several models and variants, side by side in one
//! run, each variant also checked against the reference sampler.

use crate::{Isa, NativeError, NativeOptions, NativePolicy, Precision};
use std::time::{Duration, Instant};
use tacdiff_diffusion_model::noise::{fill_standard_normal, noise_rng};
use tacdiff_diffusion_model::{Model, ModelConfig, Schedule};

/// One measured (model, variant).
#[derive(Clone, Debug)]
pub struct BenchRow {
    /// Model label (DF1..DF4 or a file name).
    pub model: String,
    /// Hidden width N.
    pub hidden: usize,
    /// Variant label.
    pub variant: String,
    /// Instruction set.
    pub isa: Isa,
    /// Median of per-action rates [actions/s].
    pub median: f64,
    /// 10th percentile of per-action rates (slow end) [actions/s].
    pub p10: f64,
    /// 90th percentile [actions/s].
    pub p90: f64,
    /// Actions timed.
    pub actions: usize,
    /// Wall time of the timed loop [s].
    pub seconds: f64,
    /// Worst relative error of the final action against the reference sampler (same noise),
    /// max |a - ref| / max |ref| over the checked cases.
    pub max_rel_err: f32,
    /// Weight bytes read per denoising call.
    pub step_bytes: usize,
    /// Times a two-thread variant fell back to one thread (the other core was busy).
    pub fallbacks: u64,
}

/// The variants compared by default: f32 and bf16, on one and two threads, plus `bf16dp`
/// (bf16 through AVX512-BF16's `vdpbf16ps` on split activations) where the CPU has it.
pub fn default_variants() -> Vec<(String, NativeOptions)> {
    let base = NativeOptions::default();
    let mut v = vec![
        ("f32 1T".into(), base),
        ("f16 1T".into(), NativeOptions { precision: Precision::F16, ..base }),
        ("bf16 1T".into(), NativeOptions { precision: Precision::Bf16, ..base }),
        ("f32 2T".into(), NativeOptions { threads: 2, ..base }),
        ("f16 2T".into(), NativeOptions { threads: 2, precision: Precision::F16, ..base }),
        ("bf16 2T".into(), NativeOptions { threads: 2, precision: Precision::Bf16, ..base }),
        ("int8 1T".into(), NativeOptions { precision: Precision::Int8, ..base }),
        ("int8 2T".into(), NativeOptions { threads: 2, precision: Precision::Int8, ..base }),
    ];
    if Isa::Avx512Bf16.available() {
        v.push((
            "bf16dp 1T".into(),
            NativeOptions { precision: Precision::Bf16, isa: Some(Isa::Avx512Bf16), ..base },
        ));
    }
    v
}

/// Random DF1..DF4 (the released architecture at N = 128..1024); only speed and agreement are
/// meaningful with random weights.
pub fn random_df_models(which: &[u32], seed: u64) -> Result<Vec<(String, Model)>, NativeError> {
    which
        .iter()
        .map(|&k| Ok((format!("DF{k}"), Model::random(&ModelConfig::df(k)?, seed + k as u64)?)))
        .collect()
}

/// A deterministic observation of raw-unit magnitudes.
pub fn sample_observation(k: u64) -> Vec<f32> {
    let scale =
        [5.0, 5.0, 8.0, 0.5, 0.5, 0.2, 5.0, 5.0, 8.0, 0.5, 0.5, 0.2, 0.01, 0.01, 0.01, 0.05, 0.05, 0.05];
    (0..36).map(|i| (((i as u64 * 7 + k * 13) as f32) * 0.61).sin() * scale[i % 18]).collect()
}

/// Worst relative error of `p` against the reference over `cases` observations and noises.
pub fn accuracy(m: &Model, p: &mut NativePolicy, cases: u64) -> Result<f32, NativeError> {
    let s = Schedule::new(&m.config);
    let mut noise = vec![0.0; m.config.noise_len()];
    let mut worst = 0.0f32;
    for k in 0..cases {
        fill_standard_normal(&mut noise_rng(1000 + k), &mut noise);
        let o = sample_observation(k);
        let r = m.sample(&s, &o, &noise, None)?;
        let a = p.act_with_noise(&o, &noise)?;
        let scale = r.iter().fold(0.0f32, |m, v| m.max(v.abs())).max(1e-6);
        let e = a.iter().zip(&r).fold(0.0f32, |e, (x, y)| e.max((x - y).abs())) / scale;
        worst = worst.max(e);
    }
    Ok(worst)
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// Times one policy for at least `seconds` (after a short warm-up).
pub fn time_policy(p: &mut NativePolicy, seconds: f64) -> Result<(f64, f64, f64, usize, f64), NativeError> {
    let obs = sample_observation(7);
    let warm = Instant::now();
    while warm.elapsed() < Duration::from_millis(200) {
        p.act_slice(&obs)?;
    }
    let mut lat = Vec::with_capacity(1 << 16);
    let t0 = Instant::now();
    let limit = Duration::from_secs_f64(seconds);
    while t0.elapsed() < limit {
        let t = Instant::now();
        p.act_slice(&obs)?;
        lat.push(t.elapsed().as_secs_f64());
    }
    let total = t0.elapsed().as_secs_f64();
    let mut rates: Vec<f64> = lat.iter().map(|l| 1.0 / l.max(1e-9)).collect();
    rates.sort_by(|a, b| a.total_cmp(b));
    Ok((percentile(&rates, 0.5), percentile(&rates, 0.1), percentile(&rates, 0.9), lat.len(), total))
}

/// Benchmarks every model with every variant, `seconds` each.
pub fn run(
    models: &[(String, Model)],
    variants: &[(String, NativeOptions)],
    seconds: f64,
    accuracy_cases: u64,
) -> Result<Vec<BenchRow>, NativeError> {
    let mut rows = Vec::new();
    for (name, m) in models {
        for (vname, opts) in variants {
            let mut p = NativePolicy::from_model(m, *opts)?;
            let max_rel_err =
                if accuracy_cases > 0 { accuracy(m, &mut p, accuracy_cases)? } else { f32::NAN };
            let (median, p10, p90, actions, secs) = time_policy(&mut p, seconds)?;
            rows.push(BenchRow {
                model: name.clone(),
                hidden: m.config.hidden,
                variant: vname.clone(),
                isa: p.isa(),
                median,
                p10,
                p90,
                actions,
                seconds: secs,
                max_rel_err,
                step_bytes: p.step_bytes(),
                fallbacks: p.fallbacks(),
            });
        }
    }
    Ok(rows)
}

/// A fixed-width table of `rows`.
pub fn format_table(rows: &[BenchRow]) -> String {
    let mut s = format!(
        "{:<6} {:>5} {:<9} {:<10} {:>9} {:>9} {:>9} {:>8} {:>8} {:>11} {:>9}\n",
        "model",
        "N",
        "variant",
        "isa",
        "median/s",
        "p10/s",
        "p90/s",
        "actions",
        "MB/step",
        "max rel err",
        "fallbacks"
    );
    for r in rows {
        s += &format!(
            "{:<6} {:>5} {:<9} {:<10} {:>9.0} {:>9.0} {:>9.0} {:>8} {:>8.2} {:>11.2e} {:>9}\n",
            r.model,
            r.hidden,
            r.variant,
            r.isa.name(),
            r.median,
            r.p10,
            r.p90,
            r.actions,
            r.step_bytes as f64 / 1e6,
            r.max_rel_err,
            r.fallbacks
        );
    }
    s
}
