//! The native sampler against the reference sampler of tacdiff-diffusion-model.

use tacdiff_core::params::{ParamValue, Params};
use tacdiff_core::policy::{Policy, PolicyContext, PolicyFactory};
use tacdiff_diffusion_model::noise::{fill_standard_normal, noise_rng};
use tacdiff_diffusion_model::{Model, ModelConfig, Schedule};
use tacdiff_policy_native::{Isa, NativeFactory, NativeOptions, NativePolicy, Precision};

fn obs(k: u64) -> Vec<f32> {
    // Raw-unit-like magnitudes: forces of a few N, torques ~0.5 Nm, velocities ~1 cm/s.
    let scale =
        [5.0, 5.0, 8.0, 0.5, 0.5, 0.2, 5.0, 5.0, 8.0, 0.5, 0.5, 0.2, 0.01, 0.01, 0.01, 0.05, 0.05, 0.05];
    (0..36).map(|i| (((i as u64 * 7 + k * 13) as f32) * 0.61).sin() * scale[i % 18]).collect()
}

fn rel_err(a: &[f32], r: &[f32]) -> f32 {
    let m = r.iter().fold(0.0f32, |m, v| m.max(v.abs())).max(1e-6);
    a.iter().zip(r).fold(0.0f32, |e, (x, y)| e.max((x - y).abs())) / m
}

/// Reference actions for a few observations and noises (cached: the reference is slow in
/// debug builds).
type Case = (Vec<f32>, Vec<f32>, Vec<f32>);

/// The largest size tested: debug builds run the kernels unoptimised.
fn big() -> usize {
    if cfg!(debug_assertions) { 256 } else { 512 }
}

fn cases(m: &Model, cases: u64) -> Vec<Case> {
    use std::collections::HashMap;
    use std::sync::{Mutex, OnceLock};
    type Cache = Mutex<HashMap<(usize, u64, u64), Vec<Case>>>;
    static CACHE: OnceLock<Cache> = OnceLock::new();
    let key = (m.config.hidden, m.fc4.bias[0].to_bits() as u64, cases);
    if let Some(v) = CACHE.get_or_init(Default::default).lock().expect("cache").get(&key) {
        return v.clone();
    }
    let s = Schedule::new(&m.config);
    let v: Vec<_> = (0..cases)
        .map(|k| {
            let mut noise = vec![0.0; m.config.noise_len()];
            fill_standard_normal(&mut noise_rng(100 + k), &mut noise);
            let o = obs(k);
            let r = m.sample(&s, &o, &noise, None).expect("reference");
            (o, noise, r)
        })
        .collect();
    CACHE.get_or_init(Default::default).lock().expect("cache").insert(key, v.clone());
    v
}

/// Worst relative error over a few observations and noises.
fn worst(m: &Model, opts: NativeOptions, n: u64) -> f32 {
    let mut p = NativePolicy::from_model(m, opts).expect("native");
    let mut w = 0.0f32;
    for (o, noise, r) in cases(m, n) {
        let a = p.act_with_noise(&o, &noise).expect("native").to_vec();
        w = w.max(rel_err(&a, &r));
    }
    w
}

#[test]
fn f32_matches_the_reference_on_every_isa_and_thread_count() {
    // Debug builds run the kernels unoptimised: fewer sizes there.
    let sizes: &[usize] = if cfg!(debug_assertions) { &[128, 256] } else { &[128, 256, 512] };
    for &n in sizes {
        let m = Model::random(&ModelConfig::with_hidden(n), n as u64).expect("model");
        for isa in [Isa::Portable, Isa::Avx2, Isa::Avx512, Isa::Avx512Bf16] {
            if !isa.available() {
                eprintln!("skipping {isa:?}: not available on this CPU");
                continue;
            }
            for threads in [1, 2] {
                let opts = NativeOptions { threads, isa: Some(isa), ..NativeOptions::default() };
                let e = worst(&m, opts, 4);
                eprintln!("N = {n} {isa:?} {threads}T f32: max rel err {e:.2e}");
                assert!(e < 1e-4, "N = {n} {isa:?} {threads} threads: {e}");
            }
        }
    }
}

#[test]
fn bf16_stays_close_to_the_reference() {
    for n in [128, big()] {
        let m = Model::random(&ModelConfig::with_hidden(n), 7 + n as u64).expect("model");
        for threads in [1, 2] {
            let opts = NativeOptions { threads, precision: Precision::Bf16, ..NativeOptions::default() };
            let e = worst(&m, opts, 4);
            eprintln!("N = {n} {threads}T bf16: max rel err {e:.2e}");
            assert!(e < 3e-2, "bf16 N = {n}: {e}");
        }
    }
}

#[test]
fn f16_stays_close_to_the_reference() {
    for n in [128, big()] {
        let m = Model::random(&ModelConfig::with_hidden(n), 5 + n as u64).expect("model");
        for (isa, threads) in [(None, 1), (None, 2), (Some(Isa::Avx2), 1), (Some(Isa::Portable), 1)] {
            if isa.is_some_and(|i: Isa| !i.available()) {
                continue;
            }
            let opts = NativeOptions { threads, isa, precision: Precision::F16, ..NativeOptions::default() };
            let e = worst(&m, opts, 4);
            eprintln!("N = {n} {isa:?} {threads}T f16: max rel err {e:.2e}");
            assert!(e < 1e-2, "f16 N = {n}: {e}");
        }
    }
}

#[test]
fn int8_stays_close_to_the_reference() {
    for n in [128, big()] {
        let m = Model::random(&ModelConfig::with_hidden(n), 9 + n as u64).expect("model");
        for (isa, threads) in [(None, 1), (None, 2), (Some(Isa::Portable), 1)] {
            let opts = NativeOptions { threads, isa, precision: Precision::Int8, ..NativeOptions::default() };
            let e = worst(&m, opts, 4);
            eprintln!("N = {n} {isa:?} {threads}T int8: max rel err {e:.2e}");
            assert!(e < 5e-2, "int8 N = {n}: {e}");
        }
    }
}

#[test]
fn normalisation_and_odd_sizes_match_the_reference() {
    let c = ModelConfig {
        hidden: 100,
        embed: 40,
        normalise: true,
        extra_steps: 3,
        steps: 20,
        ..ModelConfig::default()
    };
    let m = Model::random(&c, 3).expect("model");
    for threads in [1, 2] {
        let e = worst(&m, NativeOptions { threads, ..NativeOptions::default() }, 3);
        assert!(e < 1e-4, "{threads}: {e}");
    }
}

#[test]
fn trace_records_every_call() {
    let m = Model::random(&ModelConfig::with_hidden(128), 21).expect("model");
    let s = Schedule::new(&m.config);
    let mut noise = vec![0.0; m.config.noise_len()];
    fill_standard_normal(&mut noise_rng(5), &mut noise);
    let o = obs(1);
    let mut rt = Vec::new();
    let r = m.sample(&s, &o, &noise, Some(&mut rt)).expect("reference");
    for threads in [1, 2] {
        let mut p =
            NativePolicy::from_model(&m, NativeOptions { threads, trace: true, ..NativeOptions::default() })
                .expect("native");
        let a = p.act_with_noise(&o, &noise).expect("act").to_vec();
        let tr: Vec<Vec<f32>> = p.trace().expect("trace on").map(|t| t.to_vec()).collect();
        assert_eq!(tr.len(), 58);
        assert_eq!(tr[57], a);
        for (x, y) in tr.iter().zip(&rt) {
            assert!(rel_err(x, y) < 1e-4);
        }
        assert!(rel_err(&a, &r) < 1e-4);
    }
    let mut p = NativePolicy::from_model(&m, NativeOptions::default()).expect("native");
    p.act_with_noise(&o, &noise).expect("act");
    assert!(p.trace().is_none());
}

#[test]
fn seeds_reproduce_and_threads_agree() {
    let m = Model::random(&ModelConfig::with_hidden(256), 2).expect("model");
    let mut one =
        NativePolicy::from_model(&m, NativeOptions { seed: 9, ..NativeOptions::default() }).expect("1");
    let mut two =
        NativePolicy::from_model(&m, NativeOptions { seed: 9, threads: 2, ..NativeOptions::default() })
            .expect("2");
    let x: [f32; 36] = obs(3).try_into().expect("36");
    let a1: Vec<_> = (0..5).map(|_| one.act(&x).expect("act")).collect();
    let a2: Vec<_> = (0..5).map(|_| two.act(&x).expect("act")).collect();
    for (p, q) in a1.iter().zip(&a2) {
        assert!(rel_err(p, q) < 1e-5);
    }
    assert_ne!(a1[0], a1[1], "fresh noise per action");
    one.reset(9);
    assert_eq!(one.act(&x).expect("act"), a1[0]);
}

#[test]
fn the_noise_scale_narrows_the_samples_and_zero_makes_them_one_action() {
    let m = Model::random(&ModelConfig::with_hidden(128), 5).expect("model");
    let x: [f32; 36] = obs(4).try_into().expect("36");
    let spread = |noise_scale: f32| -> f32 {
        let mut p =
            NativePolicy::from_model(&m, NativeOptions { seed: 3, noise_scale, ..NativeOptions::default() })
                .expect("native");
        let a: Vec<[f32; 6]> = (0..40).map(|_| p.act(&x).expect("act")).collect();
        let mean = a.iter().fold([0.0f32; 6], |s, v| std::array::from_fn(|i| s[i] + v[i] / a.len() as f32));
        a.iter().map(|v| v.iter().zip(&mean).map(|(x, m)| (x - m).powi(2)).sum::<f32>()).sum::<f32>()
            / a.len() as f32
    };
    let (full, half, none) = (spread(1.0), spread(0.5), spread(0.0));
    assert!(half < full && none < 1e-12, "spread {full} at 1, {half} at 0.5, {none} at 0");
    // The same deterministic action as the reference sampler fed zero noise.
    let mut p = NativePolicy::from_model(&m, NativeOptions { noise_scale: 0.0, ..NativeOptions::default() })
        .expect("native");
    let got = p.act(&x).expect("act");
    let want =
        m.sample(&Schedule::new(&m.config), &x, &vec![0.0; m.config.noise_len()], None).expect("reference");
    assert!(rel_err(&got, &want) < 1e-4, "{got:?} against {want:?}");
    let e = NativePolicy::from_model(&m, NativeOptions { noise_scale: 1.5, ..NativeOptions::default() })
        .err()
        .expect("1.5 refused");
    assert!(e.to_string().contains("noise_scale"), "{e}");
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let m = Model::random(&ModelConfig::with_hidden(128), 4).expect("model");
    for threads in [1, 2] {
        let mut p = NativePolicy::from_model(&m, NativeOptions { threads, ..NativeOptions::default() })
            .expect("native");
        let mut x = [0.5f32; 36];
        x[12] = f32::NAN;
        let e = p.act(&x).expect_err("NaN");
        assert!(e.to_string().contains("not finite"), "{e}");
        x[12] = f32::INFINITY;
        assert!(p.act(&x).is_err());
        assert!(p.act_slice(&[0.0; 30]).is_err());
        assert!(p.act_with_noise(&[0.0; 36], &[0.0; 5]).is_err());
        // Still usable afterwards.
        assert!(p.act(&[0.5; 36]).is_ok());
    }
    assert!(NativePolicy::from_model(&m, NativeOptions { threads: 3, ..NativeOptions::default() }).is_err());
}

fn params(model: &str, extra: &[(&str, ParamValue)]) -> Params {
    let f = NativeFactory;
    let mut p = Params::defaults(f.params());
    p.set("model", ParamValue::Text(model.to_string()));
    for (k, v) in extra {
        p.set(k, v.clone());
    }
    p
}

#[test]
fn factory_builds_from_a_file_and_refuses_bad_ones() {
    let d = std::env::temp_dir().join(format!("tacdiff-native-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("dir");
    let f = NativeFactory;
    assert_eq!(f.name(), "native");
    let m = Model::random(&ModelConfig::with_hidden(128), 8).expect("model");
    let path = d.join("df1.safetensors");
    m.save(&path).expect("save");
    let ps = path.display().to_string();
    let mut pol = f.create(&params(&ps, &[("seed", ParamValue::Integer(3))])).expect("create");
    let a = pol.act(&[0.1; 36]).expect("act");
    assert!(a.iter().all(|v| v.is_finite()));
    for (k, v) in [("threads", ParamValue::Integer(2)), ("precision", ParamValue::Text("bf16".into()))] {
        assert!(f.create(&params(&ps, &[(k, v)])).is_ok());
    }
    // Bad options.
    let e = f.create(&params(&ps, &[("precision", ParamValue::Text("fp8".into()))])).err().expect("fp8");
    assert!(e.to_string().contains("fp8"), "{e}");
    assert!(f.create(&params(&ps, &[("threads", ParamValue::Integer(4))])).is_err());
    assert!(f.create(&Params::defaults(f.params())).is_err(), "model is required");
    // Missing, corrupt, wrong width, missing weight.
    assert!(f.create(&params(&d.join("none.safetensors").display().to_string(), &[])).is_err());
    let bad = d.join("bad.safetensors");
    std::fs::write(&bad, b"\x10\x00\x00\x00\x00\x00\x00\x00{garbage}").expect("write");
    let e = f.create(&params(&bad.display().to_string(), &[])).err().expect("corrupt");
    assert!(e.to_string().contains("safetensors"), "{e}");
    let wide = Model::random(&ModelConfig { obs_dim: 20, ..ModelConfig::with_hidden(128) }, 1).expect("wide");
    let wp = d.join("wide.safetensors");
    wide.save(&wp).expect("save");
    let e = f.create(&params(&wp.display().to_string(), &[])).err().expect("width");
    assert!(e.to_string().contains("36"), "{e}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bf16_on_every_isa_agrees() {
    let m = Model::random(&ModelConfig::with_hidden(256), 77).expect("model");
    for isa in [Isa::Portable, Isa::Avx2, Isa::Avx512, Isa::Avx512Bf16] {
        if !isa.available() {
            eprintln!("skipping {isa:?}: not available on this CPU");
            continue;
        }
        let opts = NativeOptions { isa: Some(isa), precision: Precision::Bf16, ..NativeOptions::default() };
        let e = worst(&m, opts, 3);
        eprintln!("N = 256 {isa:?} bf16: max rel err {e:.2e}");
        assert!(e < 3e-2, "{isa:?}: {e}");
    }
}

#[test]
fn a_clock_model_reads_the_clock_and_refuses_to_run_without_it() {
    let c = ModelConfig { clock: true, obs_dim: 19, normalise: false, ..ModelConfig::with_hidden(128) };
    let ctx = |clock_s: f64| PolicyContext { clock_s, ..PolicyContext::default() };
    let actions =
        extra_input_model_matches_the_reference(&c, "clock", &[ctx(0.0), ctx(2.5)], |x, input, c| {
            // [o_curr, clock, o_prev, clock - 6 ms]
            assert_eq!(x.len(), 38);
            assert_eq!(x[..18], input[..18]);
            assert_eq!(x[18], c.clock_s as f32);
            assert_eq!(x[19..37], input[18..]);
            assert_eq!(x[37], (c.clock_s - 0.006) as f32);
        });
    assert_ne!(actions[0], actions[1], "the clock changed nothing");
}

#[test]
fn a_pose_model_without_the_internal_wrench_reads_the_pose_and_not_f_in() {
    let c = ModelConfig {
        clock: true,
        pose: true,
        internal_wrench: false,
        obs_dim: 19,
        normalise: false,
        ..ModelConfig::with_hidden(128)
    };
    let a = PolicyContext {
        clock_s: 0.5,
        pose: [0.001, -0.002, 0.01, 0.02, -0.01, 0.03],
        pose_prev: [0.0; 6],
        tick: 0,
    };
    let b = PolicyContext { pose: [-0.001, 0.002, 0.0, 0.0, 0.01, -0.03], ..a };
    let actions = extra_input_model_matches_the_reference(&c, "pose", &[a, b], |x, input, c| {
        // [f_ext, twist, pose, clock] now, then 6 ticks back
        assert_eq!(x.len(), 38);
        assert_eq!(x[..6], input[..6]);
        assert_eq!(x[6..12], input[12..18]);
        assert_eq!(x[12..18], c.pose);
        assert_eq!(x[18], c.clock_s as f32);
        assert_eq!(x[19..25], input[18..24]);
        assert_eq!(x[25..31], input[30..36]);
        assert_eq!(x[31..37], c.pose_prev);
    });
    assert_ne!(actions[0], actions[1], "the pose changed nothing");
}

/// Saves a random model of config `c`, runs it through the `native` backend in each context
/// (same seed, same observation), checks the network input with `check` and the action against
/// the reference sampler on that input; returns the actions.
fn extra_input_model_matches_the_reference(
    c: &ModelConfig,
    name: &str,
    contexts: &[PolicyContext],
    check: impl Fn(&[f32], &[f32; 36], &PolicyContext),
) -> Vec<[f32; 6]> {
    let d = std::env::temp_dir().join(format!("tacdiff-native-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("dir");
    let m = Model::random(c, 21).expect("model");
    let path = d.join("extra.safetensors");
    m.save(&path).expect("save");
    let f = NativeFactory;
    let mut pol =
        f.create(&params(&path.display().to_string(), &[("seed", ParamValue::Integer(5))])).expect("create");
    let input: [f32; 36] = obs(3).try_into().expect("36");
    let e = pol.act(&input).expect_err("no context");
    assert!(e.to_string().contains("act_at"), "{e}");
    let s = Schedule::new(&m.config);
    let mut actions = Vec::new();
    for ctx in contexts {
        pol.reset(5);
        let a = pol.act_at(&input, ctx).expect("act_at");
        let mut x = [0.0f32; tacdiff_diffusion_model::MAX_INPUT_WIDTH];
        let n = m.config.network_input(&input, ctx, &mut x);
        check(&x[..n], &input, ctx);
        let mut rng = noise_rng(5);
        let mut noise = vec![0.0f32; m.config.noise_len()];
        fill_standard_normal(&mut rng, &mut noise);
        let r = m.sample(&s, &x[..n], &noise, None).expect("reference");
        assert!(rel_err(&a, &r) < 1e-4, "{ctx:?}: {a:?} vs {r:?}");
        actions.push(a);
    }
    let _ = std::fs::remove_dir_all(&d);
    actions
}
