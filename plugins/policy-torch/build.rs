//! An rpath to libtorch's folder, so this crate's tests find libtorch_cpu.so without
//! LD_LIBRARY_PATH. The real folder, not a link: the libraries find the NVIDIA runtime ones
//! relative to their own place.

use std::path::PathBuf;

fn main() {
    println!("cargo:rerun-if-env-changed=LIBTORCH");
    println!("cargo:rerun-if-changed=build.rs");
    if let Some(dir) = std::env::var_os("LIBTORCH") {
        let lib = PathBuf::from(dir).join("lib");
        let lib = lib.canonicalize().unwrap_or(lib);
        println!("cargo:rustc-link-arg=-Wl,-rpath,{}", lib.display());
    }
}
