//! The native sampler on the authors' released weights (read from their ONNX graphs, feature
//! `onnx`) against the reference sampler, same noise. Skips when ../shared is absent.
#![cfg(feature = "onnx")]

use std::path::PathBuf;
use tacdiff_diffusion_model::Schedule;
use tacdiff_diffusion_model::noise::{fill_standard_normal, noise_rng};
use tacdiff_diffusion_model::onnx::import;
use tacdiff_policy_native::{NativeOptions, NativePolicy, Precision, bench::sample_observation};

#[test]
fn released_weights_native_matches_reference() {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/reference/tacdiffusion-onnx");
    if !d.is_dir() {
        eprintln!("skipping: {} is absent (the released ONNX models are external fixtures)", d.display());
        return;
    }
    for n in [128, 256, 512] {
        let m = import(&d.join(format!("TacDiffusion_model_{n}.onnx"))).expect("import").model;
        let s = Schedule::new(&m.config);
        for (prec, threads, tol) in
            [(Precision::F32, 1, 1e-4), (Precision::F32, 2, 1e-4), (Precision::F16, 1, 5e-3)]
        {
            let mut p = NativePolicy::from_model(
                &m,
                NativeOptions { precision: prec, threads, ..NativeOptions::default() },
            )
            .expect("native");
            let mut noise = vec![0.0; m.config.noise_len()];
            let mut worst = 0.0f32;
            for k in 0..3 {
                fill_standard_normal(&mut noise_rng(k), &mut noise);
                let o = sample_observation(k);
                let r = m.sample(&s, &o, &noise, None).expect("reference");
                let a = p.act_with_noise(&o, &noise).expect("native");
                let scale = r.iter().fold(0.0f32, |m, v| m.max(v.abs()));
                worst = worst.max(a.iter().zip(&r).fold(0.0f32, |e, (x, y)| e.max((x - y).abs())) / scale);
            }
            eprintln!("N = {n} {prec:?} {threads}T: max rel err vs reference {worst:.2e}");
            assert!(worst < tol, "N = {n} {prec:?}: {worst}");
        }
    }
}
