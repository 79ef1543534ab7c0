//! `tacdiff serve`: the inference computer of the paper's two-computer setup.

use anyhow::Context;
use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use tacdiff_core::params::{ParamValue, Params};
use tacdiff_core::plugin::create_checked;
use tacdiff_policy_remote::resolve;
use tacdiff_policy_remote::server::Server;

/// Set by SIGINT / SIGTERM; the serving loop checks it every 50 ms at the latest.
static STOP: AtomicBool = AtomicBool::new(false);

#[cfg(unix)]
extern "C" fn on_signal(_: libc::c_int) {
    // Only an atomic store: async-signal-safe.
    STOP.store(true, Ordering::Relaxed);
}

fn install_stop_handler() {
    #[cfg(unix)]
    // SAFETY: `on_signal` only stores to an atomic, which is async-signal-safe; the handler is
    // a valid `extern "C" fn(c_int)`.
    unsafe {
        let handler = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
        libc::signal(libc::SIGINT, handler);
        libc::signal(libc::SIGTERM, handler);
    }
}

/// `tacdiff serve MODEL --listen HOST:PORT --reply HOST:PORT [--backend B] [--seed S]`.
pub fn run(model: &Path, listen: &str, reply: &str, backend: &str, seed: u64) -> anyhow::Result<ExitCode> {
    let listen = resolve("--listen", listen)?;
    let reply = resolve("--reply", reply)?;
    let registry = crate::registry::builtin();
    let factory = registry.policy(backend).ok_or_else(|| {
        anyhow::anyhow!("--backend `{backend}` is unknown (native, onnx or torch serve a model file)")
    })?;
    let specs = factory.params();
    if !specs.iter().any(|s| s.name == "model") {
        return Err(anyhow::anyhow!(
            "--backend `{backend}` takes no `model` parameter: it cannot serve a model file"
        ));
    }
    let mut params = Params::defaults(specs);
    params.set("model", ParamValue::Text(model.display().to_string()));
    if specs.iter().any(|s| s.name == "seed") {
        let seed = i64::try_from(seed).map_err(|_| anyhow::anyhow!("--seed {seed} is too large"))?;
        params.set("seed", ParamValue::Integer(seed));
    }
    let mut policy =
        create_checked(&params, || factory.create(&params)).with_context(|| model.display().to_string())?;
    let mut server = Server::bind(listen)?;
    install_stop_handler();
    let bound = server.local_addr().unwrap_or(listen);
    eprintln!("serving {} ({backend}) on {bound}, replying to {reply}; Ctrl-C stops", model.display());
    let mut last = (0u64, 0.0f64);
    let stats = server.run(reply, policy.as_mut(), &STOP, |s| {
        let dt = s.elapsed_s - last.1;
        if dt > 0.0 {
            eprintln!(
                "{:.0} s: {:.1} actions/s served ({} in all), {} observations, {} bad datagrams, {} ends",
                s.elapsed_s,
                (s.served - last.0) as f64 / dt,
                s.served,
                s.observations,
                s.bad_packets,
                s.ends
            );
        }
        last = (s.served, s.elapsed_s);
    })?;
    println!(
        "served {} actions in {:.1} s ({:.1} actions/s), {} observations, {} bad datagrams, {} non-finite actions held back, {} send errors",
        stats.served,
        stats.elapsed_s,
        stats.actions_per_s(),
        stats.observations,
        stats.bad_packets,
        stats.non_finite,
        stats.send_errors
    );
    Ok(ExitCode::SUCCESS)
}
