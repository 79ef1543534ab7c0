//! `tacdiff`: run, check and inspect force-domain insertion skills.

mod cli;
mod commands;
mod registry;

use clap::Parser;
use std::process::ExitCode;

/// Restores the default action of SIGPIPE. Rust ignores it, so a print into a closed pipe
/// (`tacdiff primitives | head -1`) fails and `println!` panics; with the default, the process
/// ends quietly as other Unix tools do (status 141 in a shell). Files are unaffected.
fn quiet_broken_pipes() {
    #[cfg(unix)]
    // SAFETY: called first thing in `main`, before any thread exists; SIG_DFL is a valid handler.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> ExitCode {
    quiet_broken_pipes();
    let cli = cli::Cli::parse();
    // The project's own crates (targets `tacdiff*`) at the level asked; dependencies at warn.
    let level = match (cli.quiet, cli.verbose) {
        (true, _) => "error",
        (false, 0) => "warn",
        (false, 1) => "info",
        (false, 2) => "debug",
        _ => "trace",
    };
    let filter = format!("warn,tacdiff={level}");
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(filter)),
        )
        .with_writer(std::io::stderr)
        .with_target(false)
        .init();
    match commands::dispatch(cli.command) {
        Ok(code) => code,
        Err(e) => {
            print_error(&e);
            ExitCode::from(1)
        }
    }
}

/// `error: outer: inner: root` on one line, as `{:#}` would print it, but without repeating a
/// cause that an error already shows in its own message (many do, and keep it as the source).
fn print_error(e: &anyhow::Error) {
    eprintln!("error: {}", tacdiff_core::error::Chain(e.as_ref()));
}
