//! `tacdiff robot`: commands for a real Franka outside a trial.

use std::process::ExitCode;

/// Automatic error recovery.
pub fn recover(address: &str, timeout_s: f64) -> anyhow::Result<ExitCode> {
    if address.trim().is_empty() {
        return Err(anyhow::anyhow!("--address: the robot's address (host or host:port) is required"));
    }
    if !(timeout_s.is_finite() && timeout_s > 0.0 && timeout_s <= 3600.0) {
        return Err(anyhow::anyhow!("--timeout-s {timeout_s}: a wait in seconds, above 0 and at most 3600"));
    }
    let timeout = std::time::Duration::from_secs_f64(timeout_s);
    let version = tacdiff_driver_franka::recover(address.trim(), timeout)?;
    println!("{address}: automatic error recovery done (FCI {version})");
    Ok(ExitCode::SUCCESS)
}
