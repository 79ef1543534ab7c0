//! Lets the `tacdiff` binary, its tests and benchmarks find the project-local native runtimes
//! (set up by `.ci/setup`) without LD_LIBRARY_PATH: an rpath per runtime folder.

fn main() {
    let root = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| ".".into());
    for lib in [".runtime/mujoco/lib"] {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{root}/{lib}");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
