//! `tacdiff robot`: commands for a real Franka outside a trial.

use std::process::ExitCode;

/// Automatic error recovery.
pub fn recover(address: &str) -> Result<ExitCode, String> {
    if address.trim().is_empty() {
        return Err("--address: the robot's address (host or host:port) is required".into());
    }
    let version = tacdiff_driver_franka::recover(address.trim()).map_err(|e| e.to_string())?;
    println!("{address}: automatic error recovery done (FCI {version})");
    Ok(ExitCode::SUCCESS)
}
