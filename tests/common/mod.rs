//! Helpers shared by the integration tests that drive the `tacdiff` binary.
#![allow(dead_code)]

pub mod alloc_count;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root (the tests' working folder).
pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Runs the binary in the repository root, without external plugin folders.
pub fn tacdiff(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tacdiff"))
        .args(args)
        .current_dir(root())
        .env_remove("TACDIFF_PLUGIN_PATH")
        .output()
        .expect("tacdiff runs")
}

/// Output bytes as text.
pub fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A fresh, empty folder for one test (`suite` keeps test binaries apart).
pub fn scratch(suite: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tacdiff-{suite}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch folder");
    d
}
