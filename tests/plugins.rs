//! External plugins: the example crate is built here, loaded through the C ABI, and misbehaving
//! or mismatched libraries are refused or contained.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use tacdiff_core::params::{ParamValue, Params};
use tacdiff_core::plugin::{PluginError, PluginKind, Registry, load_library};
use tacdiff_core::spatial::Wrench;

/// Builds the example plugin (optionally with the wrong ABI version) into its own target folder,
/// so the outer `cargo test` build lock is not involved.
fn build_example(mismatch: bool) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let target = root.join("target").join(if mismatch { "plugin-test-mismatch" } else { "plugin-test" });
    let mut cmd = Command::new(env!("CARGO"));
    cmd.args(["build", "-q", "-p", "tacdiff-example-filter", "--target-dir"]).arg(&target).current_dir(root);
    if mismatch {
        cmd.args(["--features", "simulate-abi-mismatch"]);
    }
    let status = cmd.status().expect("cargo runs");
    assert!(status.success(), "building the example plugin failed");
    let name =
        format!("{}tacdiff_example_filter.{}", std::env::consts::DLL_PREFIX, std::env::consts::DLL_EXTENSION);
    target.join("debug").join(name)
}

fn example() -> &'static Path {
    static LIB: OnceLock<PathBuf> = OnceLock::new();
    LIB.get_or_init(|| build_example(false))
}

#[test]
fn the_example_filter_loads_and_filters() {
    let mut registry = Registry::new();
    let entry = registry.load(example()).expect("loads");
    assert_eq!((entry.name.as_str(), entry.kind, entry.api_version), ("low_pass", PluginKind::Filter, 1));
    let factory = registry.filter("low_pass").expect("registered");
    let mut params = Params::default();
    params.set("time_constant_s", ParamValue::Scalar(0.009));
    let mut f = factory.create(&params).expect("creates");
    // gain = 1 ms / (9 ms + 1 ms) = 0.1: first step 0.1, second 0.19.
    let y1 = f.step(&Wrench::from_element(1.0)).expect("steps");
    let y2 = f.step(&Wrench::from_element(1.0)).expect("steps");
    assert!((y1[0] - 0.1).abs() < 1e-12 && (y2[5] - 0.19).abs() < 1e-12, "{y1:?} {y2:?}");
}

#[test]
fn a_panic_inside_the_plugin_is_contained_and_reported() {
    let lib = load_library(example()).expect("loads");
    let factory: &dyn tacdiff_core::filter::FilterFactory = &lib;
    let mut f = factory.create(&Params::default()).expect("creates");
    let err = f.step(&Wrench::from_element(f64::NAN)).expect_err("panics inside");
    match err {
        PluginError::Panicked(msg) => assert!(msg.contains("non-finite target"), "{msg}"),
        other => panic!("expected a contained panic, got {other:?}"),
    }
    // The instance is still usable after the caught panic.
    assert!(f.step(&Wrench::from_element(1.0)).is_ok());
}

#[test]
fn bad_parameters_are_the_plugins_own_error() {
    let lib = load_library(example()).expect("loads");
    let factory: &dyn tacdiff_core::filter::FilterFactory = &lib;
    let mut params = Params::default();
    params.set("time_constant_s", ParamValue::Scalar(-1.0));
    let err = factory.create(&params).err().expect("refused");
    assert!(matches!(&err, PluginError::Params(m) if m.contains("time_constant_s")), "{err:?}");
}

#[test]
fn a_library_built_for_another_api_version_is_refused() {
    let lib = build_example(true);
    let err = load_library(&lib).err().expect("refused");
    assert!(err.to_string().contains(&lib.display().to_string()), "{err}");
    match err {
        PluginError::VersionMismatch { found, expected, .. } => assert_eq!((found, expected), (2, 1)),
        other => panic!("expected a version mismatch, got {other:?}"),
    }
}

#[test]
fn a_library_without_the_entry_symbol_is_refused() {
    let candidates = [
        "/lib/x86_64-linux-gnu/libm.so.6",
        "/usr/lib/x86_64-linux-gnu/libm.so.6",
        "/lib64/libm.so.6",
        "/usr/lib64/libm.so.6",
    ];
    let Some(libm) = candidates.iter().map(Path::new).find(|p| p.exists()) else {
        eprintln!("skipped: no libm.so.6 at the usual places");
        return;
    };
    let err = load_library(libm).err().expect("refused");
    assert!(err.to_string().contains("tacdiff_plugin_entry"), "{err}");
    assert!(err.to_string().contains(&libm.display().to_string()), "{err}");
    // The system's own reason (glibc: "undefined symbol: ...") comes along.
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    assert!(err.to_string().contains("undefined symbol"), "{err}");
}

#[test]
fn a_file_that_is_not_a_library_is_refused() {
    let p = std::env::temp_dir().join(format!("tacdiff-not-a-plugin-{}.so", std::process::id()));
    // Longer than an ELF header, so the loader reads it as one and says what is wrong with it.
    std::fs::write(&p, "this is not an ELF file, only text where a shared library should be\n".repeat(4))
        .expect("write");
    let err = load_library(&p).err().expect("refused");
    assert!(matches!(err, PluginError::Load { .. }), "{err:?}");
    assert!(err.to_string().contains(&p.display().to_string()), "{err}");
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    assert!(err.to_string().contains("invalid ELF header"), "{err}");
    let _ = std::fs::remove_file(p);
}

#[test]
fn a_missing_file_is_refused_with_its_name() {
    let p = std::env::temp_dir().join(format!("tacdiff-no-such-plugin-{}.so", std::process::id()));
    let err = load_library(&p).err().expect("refused");
    assert_eq!(err.to_string(), format!("cannot load plugin {}: no such file", p.display()));
}

#[test]
fn a_bare_file_name_is_the_file_in_the_current_folder() {
    // dlopen alone would search the system's library path for `libx.so` and report it missing.
    let dir = example().parent().expect("folder");
    let name = example().file_name().expect("name");
    let out = Command::new(env!("CARGO_BIN_EXE_tacdiff"))
        .args(["plugins", "--json", "--load"])
        .arg(name)
        .current_dir(dir)
        .env_remove("TACDIFF_PLUGIN_PATH")
        .output()
        .expect("runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("\"low_pass\""));
}

#[test]
fn the_cli_lists_a_loaded_plugin_with_its_source() {
    let out = Command::new(env!("CARGO_BIN_EXE_tacdiff"))
        .args(["plugins", "--json", "--load"])
        .arg(example())
        .output()
        .expect("runs");
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let row = v["plugins"]
        .as_array()
        .and_then(|r| r.iter().find(|r| r["name"] == "low_pass").cloned())
        .expect("listed");
    assert_eq!(row["kind"], "filter");
    assert_eq!(row["api_version"], 1);
    assert_eq!(row["source"], example().display().to_string());
}

#[test]
fn discovery_on_the_plugin_path_reports_bad_libraries_without_stopping() {
    let dir = std::env::temp_dir().join(format!("tacdiff-plugin-path-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    std::fs::copy(example(), dir.join(format!("liblow_pass.{}", std::env::consts::DLL_EXTENSION)))
        .expect("copy");
    std::fs::write(dir.join(format!("libjunk.{}", std::env::consts::DLL_EXTENSION)), b"junk").expect("write");
    let out = Command::new(env!("CARGO_BIN_EXE_tacdiff"))
        .args(["plugins", "--json"])
        .env("TACDIFF_PLUGIN_PATH", &dir)
        .output()
        .expect("runs");
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert!(v["plugins"].as_array().is_some_and(|r| r.iter().any(|r| r["name"] == "low_pass")));
    assert!(String::from_utf8_lossy(&out.stderr).contains("libjunk"));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn the_plugin_guide_quotes_the_example_crate_exactly() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let guide = std::fs::read_to_string(root.join("doc/plugins.md")).expect("guide");
    for file in [
        "plugins/example-filter/src/lib.rs",
        "plugins/example-filter/Cargo.toml",
        "plugins/example-policy/src/lib.rs",
        "plugins/example-policy/Cargo.toml",
        "plugins/example-policy/trial/task.yaml",
        "plugins/example-policy/trial/tree.yaml",
        "core/abi/scripts/local-registry.sh",
    ] {
        let begin = format!("<!-- BEGIN {file} -->\n");
        let start = guide.find(&begin).unwrap_or_else(|| panic!("guide does not quote {file}")) + begin.len();
        let block = &guide[start..];
        let block = &block[block.find('\n').map_or(0, |i| i + 1)..];
        let end = block.find("```\n<!-- END -->").expect("end marker");
        let quoted = &block[..end];
        let actual = std::fs::read_to_string(root.join(file)).expect("source");
        assert_eq!(quoted, actual, "doc/plugins.md is out of date for {file}");
    }
}
