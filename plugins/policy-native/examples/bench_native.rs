//! Actions per second of the native backend for DF1..DF4 (random weights), every variant side
//! by side in one run.
//!
//! cargo run --release -p tacdiff-policy-native --example bench_native -- [--seconds 2]
//!     [--models 1,2,3,4] [--variants "f32 1T,bf16 1T,f32 2T,bf16 2T"] [--model FILE.safetensors]

use tacdiff_diffusion_model::Model;
use tacdiff_policy_native::bench;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut seconds = 2.0;
    let mut which = vec![1, 2, 3, 4];
    let mut files = Vec::new();
    let mut only: Option<Vec<String>> = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--seconds" => seconds = args.next().ok_or("--seconds N")?.parse()?,
            "--models" => {
                which = args
                    .next()
                    .ok_or("--models 1,2")?
                    .split(',')
                    .map(|s| s.trim().parse())
                    .collect::<Result<_, _>>()?
            }
            "--model" => files.push(args.next().ok_or("--model FILE")?),
            "--variants" => {
                only = Some(
                    args.next().ok_or("--variants a,b")?.split(',').map(|s| s.trim().to_string()).collect(),
                )
            }
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    let mut models = if files.is_empty() { bench::random_df_models(&which, 42)? } else { Vec::new() };
    for f in &files {
        models.push((f.clone(), Model::load(std::path::Path::new(f))?));
    }
    let mut variants = bench::default_variants();
    if let Some(only) = only {
        variants.retain(|(n, _)| only.contains(n));
    }
    println!("native backend: {seconds} s per (model, variant); rates are per action (1 / latency)");
    let rows = bench::run(&models, &variants, seconds, 3)?;
    print!("{}", bench::format_table(&rows));
    Ok(())
}
