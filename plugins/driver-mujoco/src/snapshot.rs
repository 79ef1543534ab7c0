//! Pictures of a trial (placeholder until drawn).

use crate::SceneError;
use crate::driver::MujocoDriver;
use std::path::Path;

/// Writes a side view of the driver's current state as PNG.
pub fn snapshot_png(_driver: &MujocoDriver, _path: &Path, _title: &str) -> Result<(), SceneError> {
    Err(SceneError::Io("snapshot not implemented yet".into()))
}
