//! The authors' released ONNX graphs read as native weights (feature `onnx`). The files are
//! external fixtures read from ../shared; the tests skip when they are absent.
#![cfg(feature = "onnx")]

use std::path::PathBuf;
use tacdiff_diffusion_model::onnx::import;
use tacdiff_diffusion_model::{ModelConfig, Schedule};

fn fixtures() -> Option<PathBuf> {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/reference/tacdiffusion-onnx");
    if d.is_dir() {
        Some(d)
    } else {
        eprintln!("skipping: {} is absent (the released ONNX models are external fixtures)", d.display());
        None
    }
}

#[test]
fn released_graphs_import_with_the_expected_architecture_and_schedule() {
    let Some(d) = fixtures() else { return };
    for n in [128usize, 256, 512] {
        let p = d.join(format!("TacDiffusion_model_{n}.onnx"));
        let imp = import(&p).expect("import");
        let c = &imp.model.config;
        assert_eq!(c.hidden, n);
        assert_eq!((c.embed, c.obs_dim, c.action_dim, imp.input_width), (128, 18, 6, 36));
        assert_eq!((imp.calls, c.steps, c.extra_steps), (58, 50, 8));
        assert_eq!((c.beta1, c.beta2), (1e-4, 0.02));
        assert_eq!(c.parameter_count(), ModelConfig::released_parameter_formula(n));
        let s = Schedule::new(c);
        let mut mine = Vec::new();
        for i in (1..=c.steps).rev() {
            let k = s.coefficients(i);
            mine.extend([k.a, k.b]);
            if i > 1 {
                mine.push(k.s);
            }
        }
        let worst =
            imp.schedule_constants.iter().zip(&mine).map(|(a, b)| ((a - b) / b).abs()).fold(0.0f32, f32::max);
        eprintln!(
            "N = {n}: {} nodes, time1 from {}, fc2 weight read by {} nodes, schedule worst rel diff {worst:.2e}",
            imp.nodes,
            imp.time1_source,
            imp.weight_uses.get("fc2.0.model.0.weight").copied().unwrap_or(0)
        );
        assert!(worst < 1e-4, "schedule differs: {worst}");
        // One copy of each weight, read by every call.
        assert_eq!(imp.weight_uses.get("fc2.0.model.0.weight").copied(), Some(58));
        // Sanity of the weights: the sampler runs and gives finite actions.
        let obs = [0.0f32; 36];
        let a = imp.model.sample(&s, &obs, &vec![0.0; c.noise_len()], None).expect("sample");
        assert!(a.iter().all(|v| v.is_finite()));
    }
}

#[test]
fn corrupt_onnx_is_an_error() {
    let d = std::env::temp_dir().join(format!("tacdiff-onnx-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("dir");
    let p = d.join("bad.onnx");
    std::fs::write(&p, b"\x0a\xff\xff\xff\xff garbage").expect("write");
    assert!(import(&p).is_err());
    assert!(import(&d.join("absent.onnx")).is_err());
    let _ = std::fs::remove_dir_all(&d);
}
