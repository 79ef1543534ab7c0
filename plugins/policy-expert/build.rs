//! Adds an rpath to the project-local MuJoCo library (see `.ci/setup-mujoco.sh`), so binaries and
//! tests of this crate run without LD_LIBRARY_PATH.

use std::path::PathBuf;

fn main() {
    println!("cargo:rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    let lib = match std::env::var_os("MUJOCO_DYNAMIC_LINK_DIR") {
        Some(dir) => PathBuf::from(dir),
        None => {
            let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
            manifest.join("../../.runtime/mujoco/lib")
        }
    };
    let lib = lib.canonicalize().unwrap_or(lib);
    println!("cargo:rustc-link-arg=-Wl,-rpath,{}", lib.display());
}
