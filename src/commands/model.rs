//! `tacdiff bench inference` and `tacdiff model eval`: the diffusion policy's speed and its
//! action distribution, on the project's models and on the authors' released graphs.

use anyhow::Context;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use tacdiff_diffusion_model::Model;
use tacdiff_policy_native::bench::{self, BenchRow};
use tacdiff_policy_native::{NativeOptions, NativePolicy, Precision};

/// Where the authors' released graphs are looked for: the folder `TACDIFF_RELEASED_ONNX` names,
/// else the development checkout's reference folder. They are not shipped (not ours to copy).
fn released_dir() -> Option<PathBuf> {
    if let Some(d) = std::env::var_os("TACDIFF_RELEASED_ONNX") {
        return Some(PathBuf::from(d)).filter(|d| d.is_dir());
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let d = root.join("../shared/reference/tacdiffusion-onnx");
    d.is_dir().then_some(d)
}

/// A model from a safetensors file (the project's) or an ONNX file (the released whole-sampler
/// graphs, whose weights are read as native weights).
pub fn load_model(path: &Path) -> anyhow::Result<Model> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("onnx") => Ok(tacdiff_diffusion_model::onnx::import(path)?.model),
        _ => Ok(Model::load(path)?),
    }
}

fn row_json(r: &BenchRow, calls: usize) -> serde_json::Value {
    serde_json::json!({
        "model": r.model, "neurons": r.hidden, "backend": "native", "variant": r.variant,
        "isa": format!("{:?}", r.isa), "network_calls": calls,
        "actions_per_s_median": r.median, "actions_per_s_p10": r.p10, "actions_per_s_p90": r.p90,
        "actions": r.actions, "max_rel_err_vs_reference": r.max_rel_err, "weight_mb_per_call": r.step_bytes as f64 / 1e6,
    })
}

/// `tacdiff bench inference`.
pub fn bench_inference(seconds: f64, json: bool, all_variants: bool) -> anyhow::Result<ExitCode> {
    let mut models = bench::random_df_models(&[1, 2, 3, 4], 7)?;
    let mut released: Vec<(String, PathBuf)> = Vec::new();
    match released_dir() {
        Some(d) => {
            for (n, k) in [(128, 1), (256, 2), (512, 3)] {
                let p = d.join(format!("TacDiffusion_model_{n}.onnx"));
                if p.is_file() {
                    models.push((format!("released-DF{k}"), load_model(&p)?));
                    released.push((format!("released-DF{k}"), p));
                }
            }
        }
        None => eprintln!(
            "note: the authors' released graphs (TacDiffusion_model_128/256/512.onnx, not shipped) were not found: \
             released-DF rows skipped (TACDIFF_RELEASED_ONNX=FOLDER adds them)"
        ),
    }
    let base = NativeOptions::default();
    let variants: Vec<(String, NativeOptions)> = if all_variants {
        bench::default_variants()
    } else {
        vec![
            ("f32 1T".into(), base),
            ("f32 2T".into(), NativeOptions { threads: 2, ..base }),
            ("f16 1T".into(), NativeOptions { precision: Precision::F16, ..base }),
        ]
    };
    eprintln!("timing {} models x {} variants, {seconds} s each ...", models.len(), variants.len());
    let rows = bench::run(&models, &variants, seconds, 2)?;
    let calls = models.first().map_or(58, |(_, m)| m.config.steps + m.config.extra_steps);
    // ONNX Runtime on the project's whole-sampler export of the same models (one session call
    // per action, the same 58 network calls), then libtorch on the same weights and noise
    // (58 module calls), then ONNX Runtime on the authors' graphs as released.
    let mut other: Vec<OtherRow> = Vec::new();
    let mut timed = |backend: &'static str, variant: &'static str, rows: Vec<(String, usize, Rates)>| {
        for (model, neurons, r) in rows {
            other.push(OtherRow { model, neurons, backend, variant, rates: r });
        }
    };
    timed("onnx", "ort 1T, project export", each(&models, "onnx", |m| onnx_rates(m, seconds)));
    timed("torch", "libtorch 1T", each(&models, "torch", |m| torch_rates(m, seconds)));
    let mut released_graph = Vec::new();
    for (name, path) in &released {
        match tacdiff_policy_onnx::OnnxPolicy::load(path, &tacdiff_policy_onnx::OnnxOptions::default()) {
            Ok(mut p) => {
                let obs = bench::sample_observation(1);
                let hidden = models.iter().find(|(n, _)| n == name).map_or(0, |(_, m)| m.config.hidden);
                match rates(seconds, || p.act_slice(&obs).map(|_| ()).map_err(anyhow::Error::from)) {
                    Ok(r) => released_graph.push((name.clone(), hidden, r)),
                    Err(e) => eprintln!("note: {}: {e}", path.display()),
                }
            }
            Err(e) => {
                eprintln!("note: released-graph rows skipped: {e}");
                break;
            }
        }
    }
    timed("onnx", "ort 1T, released graph", released_graph);
    if json {
        let mut v: Vec<_> = rows.iter().map(|r| row_json(r, calls)).collect();
        for o in &other {
            v.push(serde_json::json!({
                "model": o.model, "neurons": o.neurons, "backend": o.backend, "variant": o.variant,
                "network_calls": calls, "actions_per_s_median": o.rates.0, "actions_per_s_p10": o.rates.1,
                "actions_per_s_p90": o.rates.2, "actions": o.rates.3,
            }));
        }
        super::vocab::print(serde_json::json!({"results": v}))?;
    } else {
        print!("{}", bench::format_table(&rows));
        for o in &other {
            let (median, p10, p90, actions) = o.rates;
            println!(
                "{:<14} {:>5} {:<6} {:<24} median {median:.0}/s  p10 {p10:.0}  p90 {p90:.0}  ({actions} actions)",
                o.model, o.neurons, o.backend, o.variant
            );
        }
        println!(
            "backends: native (pure Rust), onnx (ONNX Runtime 1.31: the project's export with the noise as an input, \
             or the released graph with in-graph noise), torch (libtorch 2.15). {calls} network calls per action."
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// Median, p10 and p90 actions per second, and the number of actions timed.
type Rates = (f64, f64, f64, usize);

/// A benchmark row of a backend other than native.
struct OtherRow {
    model: String,
    neurons: usize,
    backend: &'static str,
    variant: &'static str,
    rates: Rates,
}

/// `time` for every model, stopping at the first failure (a missing runtime), with a note.
fn each(
    models: &[(String, Model)],
    backend: &str,
    mut time: impl FnMut(&Model) -> anyhow::Result<Rates>,
) -> Vec<(String, usize, Rates)> {
    let mut out = Vec::new();
    for (name, m) in models {
        match time(m) {
            Ok(r) => out.push((name.clone(), m.config.hidden, r)),
            Err(e) => {
                eprintln!("note: {backend} rows skipped: {e}");
                break;
            }
        }
    }
    out
}

/// Actions per second of the torch backend on `m`: median, p10, p90.
fn torch_rates(m: &Model, seconds: f64) -> anyhow::Result<Rates> {
    let mut p = tacdiff_policy_torch::TorchPolicy::from_model(m, 0, 1)?;
    let obs = bench::sample_observation(1);
    rates(seconds, || p.act_slice(&obs).map(|_| ()).map_err(anyhow::Error::from))
}

/// Actions per second of ONNX Runtime on the project's sampler export of `m`: median, p10, p90.
fn onnx_rates(m: &Model, seconds: f64) -> anyhow::Result<Rates> {
    let mut p = tacdiff_policy_onnx::OnnxPolicy::from_model(m, &tacdiff_policy_onnx::OnnxOptions::default())?;
    let obs = bench::sample_observation(1);
    rates(seconds, || p.act_slice(&obs).map(|_| ()).map_err(anyhow::Error::from))
}

/// Times `act` one call at a time for `seconds` (after one warm-up call, at least 5 calls):
/// median, p10 and p90 of the per-call rate, and the call count.
fn rates(seconds: f64, mut act: impl FnMut() -> anyhow::Result<()>) -> anyhow::Result<Rates> {
    act()?;
    let mut rates = Vec::new();
    let start = std::time::Instant::now();
    while start.elapsed().as_secs_f64() < seconds || rates.len() < 5 {
        let t0 = std::time::Instant::now();
        std::hint::black_box(act()?);
        rates.push(1.0 / t0.elapsed().as_secs_f64());
    }
    rates.sort_by(|a, b| a.total_cmp(b));
    let q = |f: f64| rates[((rates.len() - 1) as f64 * f).round() as usize];
    Ok((q(0.5), q(0.1), q(0.9), rates.len()))
}

/// `tacdiff model convert`.
pub fn convert(model: &Path, dtype: crate::cli::WeightDtypeArg, out: &Path) -> anyhow::Result<ExitCode> {
    let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same(model, out) {
        return Err(anyhow::anyhow!("--out {} is the model itself; write another file", out.display()));
    }
    let m = load_model(model)?;
    let dtype = match dtype {
        crate::cli::WeightDtypeArg::F32 => tacdiff_diffusion_model::WeightDtype::F32,
        crate::cli::WeightDtypeArg::F16 => tacdiff_diffusion_model::WeightDtype::F16,
    };
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    m.save_as(out, dtype).with_context(|| format!("writing {}", out.display()))?;
    // What the rounding did: the largest change of any weight, read back as every backend reads it.
    let back = load_model(out)?;
    let mut worst = 0.0f32;
    for ((_, _, a), (_, _, b)) in m.tensors().into_iter().zip(back.tensors()) {
        for (x, y) in a.iter().zip(b.iter()) {
            worst = worst.max((x - y).abs() / x.abs().max(1e-3));
        }
    }
    let bytes = std::fs::metadata(out).map(|m| m.len()).unwrap_or(0);
    println!(
        "wrote {} ({bytes} bytes, {:?}) and {}; largest relative change of a weight {worst:.2e}",
        out.display(),
        dtype,
        tacdiff_diffusion_model::config_path(out).display()
    );
    Ok(ExitCode::SUCCESS)
}

/// One sampled action per call.
type Sampler = dyn FnMut(&[f32]) -> anyhow::Result<[f32; 6]>;

/// `tacdiff model eval`.
pub fn eval(model: &Path, obs: &str, samples: usize, seed: u64, backend: &str) -> anyhow::Result<ExitCode> {
    if !["native", "onnx", "torch"].contains(&backend) {
        return Err(anyhow::anyhow!("backend `{backend}` is unknown (available: native, onnx, torch)"));
    }
    let x: Vec<f32> = obs
        .split(',')
        .map(|v| v.trim().parse::<f32>().map_err(|_| anyhow::anyhow!("--obs: `{v}` is not a number")))
        .collect::<Result<_, _>>()?;
    // A model with extra inputs (clock, pose, no internal wrench) takes its own network input.
    let width = if model.extension().and_then(|e| e.to_str()) == Some("onnx") {
        36
    } else {
        // A file that does not load is reported below, after the input's own check.
        match load_model(model) {
            Ok(m) if m.config.has_extra_inputs() => m.config.input_width(),
            _ => 36,
        }
    };
    if x.len() != width {
        return Err(anyhow::Error::msg(if width == 36 {
            format!("--obs needs 36 values (current then previous observation), got {}", x.len())
        } else {
            format!(
                "--obs needs {width} values for this model (its network input: the current then the previous \
                 observation, each {} values in its layout; see model.json), got {}",
                width / 2,
                x.len()
            )
        }));
    }
    if samples == 0 {
        return Err(anyhow::anyhow!("--samples must be at least 1"));
    }
    // The onnx backend runs a released graph as it is (its noise is drawn inside the graph, so
    // the seed does not reproduce it) or the project's sampler export of a safetensors model.
    let mut act: Box<Sampler> = if backend == "onnx" {
        let opts = tacdiff_policy_onnx::OnnxOptions { seed, ..Default::default() };
        let mut p = if model.extension().and_then(|e| e.to_str()) == Some("onnx") {
            tacdiff_policy_onnx::OnnxPolicy::load(model, &opts)
        } else {
            tacdiff_policy_onnx::OnnxPolicy::from_model(&load_model(model)?, &opts)
        }?;
        Box::new(move |x: &[f32]| Ok(p.act_slice(x)?))
    } else if backend == "torch" {
        let mut p = tacdiff_policy_torch::TorchPolicy::from_model(&load_model(model)?, seed, 1)?;
        Box::new(move |x: &[f32]| {
            let a = p.act_slice(x)?;
            let mut out = [0f32; 6];
            out.copy_from_slice(&a[..6]);
            Ok(out)
        })
    } else {
        let m = load_model(model)?;
        let mut p = NativePolicy::from_model(&m, NativeOptions { seed, ..NativeOptions::default() })?;
        Box::new(move |x: &[f32]| {
            let a = p.act_slice(x)?;
            let mut out = [0f32; 6];
            out.copy_from_slice(&a[..6]);
            Ok(out)
        })
    };
    let mut sum = [0f64; 6];
    let mut sq = [0f64; 6];
    for _ in 0..samples {
        let a = act(&x)?;
        for i in 0..6 {
            sum[i] += a[i] as f64;
            sq[i] += (a[i] as f64).powi(2);
        }
    }
    let n = samples as f64;
    let mean: Vec<f64> = sum.iter().map(|s| s / n).collect();
    let std: Vec<f64> = sq.iter().zip(&mean).map(|(q, m)| (q / n - m * m).max(0.0).sqrt()).collect();
    println!(
        "{}",
        super::vocab::document(
            serde_json::json!({"mean": mean, "std": std, "backend": backend, "samples": samples, "model": model.display().to_string()})
        )
    );
    Ok(ExitCode::SUCCESS)
}
