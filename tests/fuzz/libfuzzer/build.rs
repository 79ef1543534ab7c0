//! Lets the fuzz binaries find the project-local MuJoCo library (the object parser lives in
//! the MuJoCo driver, which links it) without LD_LIBRARY_PATH, as the root build script does.

use std::path::PathBuf;

fn main() {
    println!("cargo:rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    println!("cargo:rerun-if-changed=build.rs");
    let lib = match std::env::var_os("MUJOCO_DYNAMIC_LINK_DIR") {
        Some(dir) => PathBuf::from(dir),
        None => PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default())
            .join("../../../.runtime/mujoco/lib"),
    };
    let lib = lib.canonicalize().unwrap_or(lib);
    println!("cargo:rustc-link-arg=-Wl,-rpath,{}", lib.display());
}
