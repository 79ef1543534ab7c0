use std::collections::BTreeMap;
use tacdiff_diffusion_model::noise::{fill_standard_normal, noise_rng};
use tacdiff_diffusion_model::{Model, ModelConfig, ModelError, Schedule, WeightDtype, layout};

fn tmpdir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("tacdiff-dm-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).expect("tmp dir");
    d
}

#[test]
fn parameter_count_matches_the_closed_form() {
    let expected = [(128, 155_056), (256, 322_608), (512, 854_320), (1024, 2_704_176)];
    for (n, count) in expected {
        let c = ModelConfig::with_hidden(n);
        assert_eq!(c.parameter_count(), count, "N = {n}");
        assert_eq!(ModelConfig::released_parameter_formula(n), count);
        // Plus 6N BatchNorm running statistics in the file.
        let total: usize = layout::tensor_specs(&c).iter().map(|s| s.numel()).sum();
        assert_eq!(total, count + 6 * n);
    }
    for k in 1..=4 {
        assert_eq!(ModelConfig::df(k).expect("df").hidden, 64 << k);
    }
    assert!(ModelConfig::df(5).is_err());
}

#[test]
fn schedule_indexing_follows_the_released_code() {
    let c = ModelConfig::default();
    let s = Schedule::new(&c);
    assert_eq!(s.beta.len(), 51);
    let (b1, b2) = (1e-4, 0.02);
    assert_eq!(s.beta[0], b1);
    assert!((s.beta[1] - b1).abs() < 1e-15);
    assert!((s.beta[2] - (b1 + (b2 - b1) / 49.0)).abs() < 1e-15);
    assert!((s.beta[50] - b2).abs() < 1e-15);
    // alpha_bar includes index 0.
    assert!((s.alpha_bar[0] - (1.0 - b1)).abs() < 1e-12);
    assert!((s.alpha_bar[1] - (1.0 - b1) * (1.0 - b1)).abs() < 1e-12);
    let prod: f64 = (0..=50).map(|i| 1.0 - s.beta[i]).product();
    assert!((s.alpha_bar[50] - prod).abs() < 1e-12);
    // 58 calls: i = 50..=2 with noise, then nine calls at i = 1 (one regular, eight extra).
    assert_eq!(s.calls(), 58);
    let idx: Vec<usize> = (0..58).map(|c| s.index_of_call(c)).collect();
    assert_eq!(idx[0], 50);
    assert_eq!(idx[48], 2);
    assert!(idx[49..].iter().all(|&i| i == 1));
    assert_eq!((0..58).filter(|&c| s.noise_offset(c, 6).is_some()).count(), 49);
    assert_eq!(s.noise_offset(48, 6), Some(49 * 6));
    assert_eq!(c.noise_len(), 300);
    let k = s.coefficients(1);
    assert_eq!(k.s, 0.0);
    assert!((k.t - 0.02).abs() < 1e-9);
    let k = s.coefficients(50);
    assert!((k.a as f64 - 1.0 / (1.0 - s.beta[50]).sqrt()).abs() < 1e-6);
    assert!((k.b as f64 - s.beta[50] / (1.0 - s.alpha_bar[50]).sqrt()).abs() < 1e-6);
    assert!((k.s as f64 - s.beta[50].sqrt()).abs() < 1e-7);
    // The paper's value is a config value.
    let paper = ModelConfig { beta2: 0.01, ..ModelConfig::default() };
    assert!((Schedule::new(&paper).beta[50] - 0.01).abs() < 1e-15);
    // The first sampling step of the released graph: 1/sqrt(1 - 0.02).
    assert!((s.coefficients(50).a - 1.010_152_5).abs() < 1e-6);
}

#[test]
fn save_and_load_round_trip() {
    let d = tmpdir("roundtrip");
    let m = Model::random(&ModelConfig::with_hidden(128), 7).expect("random");
    let p = d.join("df1.safetensors");
    m.save(&p).expect("save");
    assert!(d.join("df1.json").exists());
    let back = Model::load(&p).expect("load");
    assert_eq!(back, m);
    // Without the JSON beside it the metadata is used.
    std::fs::remove_file(d.join("df1.json")).expect("rm");
    assert_eq!(Model::load(&p).expect("load from metadata"), m);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_f16_file_is_half_the_size_and_reads_back_within_its_rounding() {
    let d = tmpdir("f16");
    let m = Model::random(&ModelConfig::with_hidden(128), 7).expect("random");
    let (p32, p16) = (d.join("f32.safetensors"), d.join("f16.safetensors"));
    m.save(&p32).expect("save f32");
    m.save_as(&p16, WeightDtype::F16).expect("save f16");
    let (n32, n16) =
        (std::fs::metadata(&p32).expect("f32").len(), std::fs::metadata(&p16).expect("f16").len());
    assert!(n16 * 100 < n32 * 52, "{n16} bytes against {n32}");
    let back = Model::load(&p16).expect("load f16");
    assert_eq!(back.config, m.config);
    assert_ne!(back, m, "f16 rounds the weights");
    let mut worst = 0.0f32;
    for ((na, _, a), (nb, _, b)) in m.tensors().into_iter().zip(back.tensors()) {
        assert_eq!(na, nb);
        for (x, y) in a.iter().zip(b.iter()) {
            // Half floats keep 11 significant bits: a relative error of at most 2^-11 (normal
            // numbers), or an absolute one below 2^-24 for the smallest.
            worst = worst.max((x - y).abs() / x.abs().max(6.1e-5));
        }
    }
    assert!(worst > 0.0 && worst <= 4.9e-4, "largest relative change {worst}");
    // Stored again as f32 it is the rounded model exactly.
    back.save(&p32).expect("save again");
    assert_eq!(Model::load(&p32).expect("load"), back);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_files_are_clear_errors() {
    let d = tmpdir("bad");
    let m = Model::random(&ModelConfig::with_hidden(128), 1).expect("random");
    let p = d.join("m.safetensors");
    m.save(&p).expect("save");
    // Corrupt: truncated and garbage.
    let bytes = std::fs::read(&p).expect("read");
    std::fs::write(&p, &bytes[..bytes.len() / 2]).expect("write");
    assert!(matches!(Model::load(&p), Err(ModelError::Corrupt { .. })), "{:?}", Model::load(&p).err());
    std::fs::write(&p, b"not a model at all").expect("write");
    assert!(matches!(Model::load(&p), Err(ModelError::Corrupt { .. })));
    // Missing file.
    assert!(matches!(Model::load(&d.join("absent.safetensors")), Err(ModelError::Io { .. })));
    // Bad config JSON.
    std::fs::write(&p, &bytes).expect("write");
    std::fs::write(d.join("m.json"), "{\"hidden\": \"wide\"}").expect("write");
    assert!(matches!(Model::load(&p), Err(ModelError::ConfigJson { .. })));
    std::fs::write(d.join("m.json"), "{\"hiden\": 128}").expect("write");
    assert!(matches!(Model::load(&p), Err(ModelError::ConfigJson { .. })));
    // Config says N = 256 for a N = 128 file: shape error.
    std::fs::write(d.join("m.json"), ModelConfig::with_hidden(256).to_json()).expect("write");
    assert!(matches!(Model::load(&p), Err(ModelError::Shape { .. })));
    // Missing weight.
    let mut t: BTreeMap<String, (Vec<usize>, Vec<f32>)> =
        m.tensors().into_iter().map(|(n, s, d)| (n, (s, d.to_vec()))).collect();
    let fc2 = t.remove("fc2.0.model.0.weight").expect("fc2");
    let e = Model::from_tensors(&m.config, &t).expect_err("missing");
    assert!(e.to_string().contains("fc2.0.model.0.weight"), "{e}");
    // Non-finite weight.
    let mut bad = fc2.clone();
    bad.1[3] = f32::NAN;
    t.insert("fc2.0.model.0.weight".into(), bad);
    assert!(matches!(Model::from_tensors(&m.config, &t), Err(ModelError::NonFinite(_))));
    // A model whose input is not 36 wide.
    let wide = ModelConfig { obs_dim: 20, ..ModelConfig::with_hidden(128) };
    let mw = Model::random(&wide, 2).expect("random");
    mw.save(&p).expect("save");
    std::fs::write(d.join("m.json"), ModelConfig::with_hidden(128).to_json()).expect("write");
    let e = Model::load(&p).expect_err("width");
    assert!(e.to_string().contains("40 inputs"), "{e}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn nan_observation_is_refused() {
    let m = Model::random(&ModelConfig::with_hidden(128), 3).expect("random");
    let s = Schedule::new(&m.config);
    let noise = vec![0.1; m.config.noise_len()];
    let mut obs = [0.5f32; 36];
    obs[7] = f32::NAN;
    assert!(matches!(m.sample(&s, &obs, &noise, None), Err(ModelError::Input(_))));
    assert!(matches!(m.sample(&s, &obs[..30], &noise, None), Err(ModelError::Input(_))));
    assert!(matches!(m.sample(&s, &[0.5; 36], &noise[..10], None), Err(ModelError::Input(_))));
}

#[test]
fn forward_matches_a_hand_written_evaluation() {
    // An independent f64 evaluation of the formulas in the crate docs.
    let m = Model::random(&ModelConfig::with_hidden(128), 11).expect("random");
    let c = &m.config;
    let obs: Vec<f32> = (0..36).map(|i| ((i as f32) * 0.37).sin() * 3.0).collect();
    let y = [0.3f32, -1.2, 0.7, 0.05, -0.4, 1.1];
    let t = 0.42f32;
    let lin = |l: &tacdiff_diffusion_model::Linear, x: &[f64]| -> Vec<f64> {
        (0..l.out)
            .map(|r| l.row(r).iter().zip(x).map(|(w, v)| *w as f64 * v).sum::<f64>() + l.bias[r] as f64)
            .collect()
    };
    let lrelu =
        |v: Vec<f64>| -> Vec<f64> { v.into_iter().map(|x| if x > 0.0 { x } else { 0.01 * x }).collect() };
    let emb = |o: &[f32]| -> Vec<f64> {
        let o: Vec<f64> = o.iter().map(|v| *v as f64).collect();
        lin(&m.obs2, &lrelu(lin(&m.obs1, &o))).into_iter().map(|v| -v).collect()
    };
    let yd: Vec<f64> = y.iter().map(|v| *v as f64).collect();
    let ye = lin(&m.act2, &lrelu(lin(&m.act1, &yd)));
    let te = lin(&m.time2, &m.time1.weight.iter().map(|w| (*w as f64 * t as f64).sin()).collect::<Vec<_>>());
    let block = |k: usize, x: &[f64]| -> Vec<f64> {
        let bn = &m.bn[k];
        lin(&m.fc[k], x)
            .iter()
            .enumerate()
            .map(|(r, v)| {
                let z = (v - bn.running_mean[r] as f64) / (bn.running_var[r] as f64 + 1e-5).sqrt()
                    * bn.weight[r] as f64
                    + bn.bias[r] as f64;
                z * 0.5 * (1.0 + libm_erf(z / 2f64.sqrt()))
            })
            .collect()
    };
    let mut x1 = emb(&obs[..18]);
    x1.extend(emb(&obs[18..]));
    x1.extend(&ye);
    x1.extend(&te);
    let h1 = block(0, &x1);
    let skip = |h: &[f64]| -> Vec<f64> {
        h.iter().map(|v| v / 1.414).chain(yd.iter().copied()).chain([t as f64]).collect()
    };
    let s1 = skip(&h1);
    let h2: Vec<f64> = block(1, &s1).iter().zip(&s1).map(|(a, b)| a + b).collect();
    let s2 = skip(&h2);
    let h3: Vec<f64> = block(2, &s2).iter().zip(&s2).map(|(a, b)| a + b).collect();
    let mut x4 = h3.clone();
    x4.extend(&yd);
    x4.push(t as f64);
    let eps64 = lin(&m.fc4, &x4);
    let eps = m.forward(&obs, &y, t);
    assert_eq!(eps.len(), c.action_dim);
    for (a, b) in eps.iter().zip(&eps64) {
        assert!((*a as f64 - b).abs() <= 1e-5 * (1.0 + b.abs()), "{a} vs {b}");
    }
}

fn libm_erf(x: f64) -> f64 {
    // Abramowitz-Stegun 7.1.26 is too coarse; integrate instead (Simpson, 2000 panels).
    let n = 2000;
    let h = x / n as f64;
    let f = |u: f64| (-u * u).exp();
    let mut s = f(0.0) + f(x);
    for i in 1..n {
        s += f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    s * h / 3.0 * 2.0 / std::f64::consts::PI.sqrt()
}

#[test]
fn sampler_is_reproducible_and_traces_every_call() {
    let m = Model::random(&ModelConfig::with_hidden(128), 5).expect("random");
    let s = Schedule::new(&m.config);
    let mut noise = vec![0.0; m.config.noise_len()];
    fill_standard_normal(&mut noise_rng(9), &mut noise);
    let obs: Vec<f32> = (0..36).map(|i| (i as f32 * 0.1).cos()).collect();
    let mut trace = Vec::new();
    let a = m.sample(&s, &obs, &noise, Some(&mut trace)).expect("sample");
    let b = m.sample(&s, &obs, &noise, None).expect("sample");
    assert_eq!(a, b);
    assert_eq!(trace.len(), 58);
    assert_eq!(trace[57], a);
    assert!(a.iter().all(|v| v.is_finite()));
    // Same seed, same noise.
    let mut n2 = vec![0.0; noise.len()];
    fill_standard_normal(&mut noise_rng(9), &mut n2);
    assert_eq!(noise, n2);
    let mean = noise.iter().sum::<f32>() / noise.len() as f32;
    let var = noise.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / noise.len() as f32;
    assert!(mean.abs() < 0.2 && (var - 1.0).abs() < 0.25, "{mean} {var}");
}

#[test]
fn normalisation_is_a_config_value() {
    let c = ModelConfig { normalise: true, ..ModelConfig::with_hidden(128) };
    let m = Model::random(&c, 4).expect("random");
    let d = tmpdir("norm");
    let p = d.join("n.safetensors");
    m.save(&p).expect("save");
    assert_eq!(Model::load(&p).expect("load"), m);
    let s = Schedule::new(&c);
    let a = m.sample(&s, &[0.2; 36], &vec![0.3; c.noise_len()], None).expect("sample");
    assert_eq!(a.len(), 6);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_input_layout_is_checked_and_the_clock_stops_at_its_limit() {
    use tacdiff_core::policy::PolicyContext;
    // Extra inputs need the matching observation width.
    let mut c = ModelConfig { pose: true, ..ModelConfig::with_hidden(128) };
    let e = c.validate().expect_err("obs_dim 18 with the pose");
    assert!(e.to_string().contains("need obs_dim = 24"), "{e}");
    c.obs_dim = c.layout_obs_dim();
    c.validate().expect("24 with the pose");
    c.clock_max_s = Some(4.0);
    assert!(c.validate().expect_err("a limit without the clock").to_string().contains("clock_max_s"));
    c.clock = true;
    c.obs_dim = c.layout_obs_dim();
    c.validate().expect("pose, clock and its limit");
    c.clock_max_s = Some(-1.0);
    assert!(c.validate().is_err());
    c.clock_max_s = Some(4.0);
    let input: [f32; 36] = std::array::from_fn(|i| i as f32);
    let mut x = [0.0f32; tacdiff_diffusion_model::MAX_INPUT_WIDTH];
    for (clock_s, now, before) in [(1.0, 1.0, 0.994), (9.0, 4.0, 4.0)] {
        let ctx = PolicyContext { clock_s, pose: [0.5; 6], pose_prev: [0.25; 6], tick: 0 };
        let n = c.network_input(&input, &ctx, &mut x);
        assert_eq!(n, 50);
        assert_eq!(x[..18], input[..18]);
        assert_eq!((x[18], x[23], x[24]), (0.5, 0.5, now as f32), "clock {clock_s}");
        assert_eq!((x[25], x[43], x[48], x[49]), (18.0, 0.25, 0.25, before as f32), "clock {clock_s}");
    }
    // The JSON of a paper model is unchanged: no new keys beyond the flags' defaults.
    let paper = ModelConfig::with_hidden(128);
    assert!(!paper.has_extra_inputs());
    assert!(!paper.to_json().contains("clock_max_s"));
    let round = ModelConfig::from_json(&c.to_json(), "test").expect("round trip");
    assert_eq!(round, c);
}

#[test]
fn the_clock_knots_interpolate_the_clamped_clock_and_are_checked() {
    use tacdiff_core::policy::PolicyContext;
    let mut c =
        ModelConfig { clock: true, clock_knots: 5, internal_wrench: false, ..ModelConfig::with_hidden(128) };
    c.obs_dim = c.layout_obs_dim();
    assert_eq!(c.obs_dim, 12 + 1 + 5);
    let e = c.validate().expect_err("knots without a limit");
    assert!(e.to_string().contains("clock_knots = 5"), "{e}");
    c.clock_max_s = Some(4.0);
    c.validate().expect("5 knots over 4 s");
    let input = [0.0f32; 36];
    let mut x = [0.0f32; tacdiff_diffusion_model::MAX_INPUT_WIDTH];
    // Knots at 0, 1, 2, 3, 4 s; the previous observation is 6 ms earlier.
    for (clock_s, now) in [
        (0.0, [1.0, 0.0, 0.0, 0.0, 0.0]),
        (2.25, [0.0, 0.0, 0.75, 0.25, 0.0]),
        (7.0, [0.0, 0.0, 0.0, 0.0, 1.0]),
    ] {
        let ctx = PolicyContext { clock_s, pose: [0.0; 6], pose_prev: [0.0; 6], tick: 0 };
        assert_eq!(c.network_input(&input, &ctx, &mut x), 36);
        for (k, want) in now.iter().enumerate() {
            assert!((x[13 + k] - want).abs() < 1e-6, "clock {clock_s}, knot {k}: {} not {want}", x[13 + k]);
        }
        let sum: f32 = x[18 + 13..36].iter().sum();
        if clock_s > 0.0 {
            assert!((sum - 1.0).abs() < 1e-6, "previous observation's knots sum to {sum}");
        } else {
            // The hand-over's previous observation lies 6 ms before the first knot.
            assert!((x[18 + 13] - 0.994).abs() < 1e-6 && (sum - 0.994).abs() < 1e-6, "{:?}", &x[31..36]);
        }
    }
    let round = ModelConfig::from_json(&c.to_json(), "test").expect("round trip");
    assert_eq!(round, c);
    for bad in [1, tacdiff_diffusion_model::MAX_CLOCK_KNOTS + 1] {
        c.clock_knots = bad;
        c.obs_dim = c.layout_obs_dim();
        assert!(c.validate().expect_err("bad count").to_string().contains("clock_knots"), "{bad} knots");
    }
    // An older model.json (no key) reads as no knots.
    assert!(!ModelConfig::with_hidden(128).to_json().contains("clock_knots"));
}
