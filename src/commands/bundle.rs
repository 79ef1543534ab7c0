//! `tacdiff bundle --out DIR`: a copy of this binary and the native runtimes it uses (MuJoCo,
//! libtorch with the libraries it links, ONNX Runtime) that runs from wherever DIR is moved.
//!
//! The build links MuJoCo and libtorch with a RUNPATH into the checkout's `.runtime/`, so the
//! binary alone cannot leave the checkout. The bundle's launcher (`DIR/bin/tacdiff`) puts the
//! bundle's own library folder on LD_LIBRARY_PATH, which the dynamic loader searches before a
//! DT_RUNPATH, checks first that every library is there (a missing one is named, with the wheel
//! it comes from, instead of the loader's bare "cannot open shared object file"), and points
//! ONNX Runtime, which is loaded at run time, at the bundle's copy.

use anyhow::Context;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The pinned versions, read from the set-up scripts that install them, so the launcher's advice
/// cannot drift from what `.ci/setup` installs.
const MUJOCO_SETUP: &str = include_str!("../../.ci/setup-mujoco.sh");
const TORCH_SETUP: &str = include_str!("../../plugins/policy-torch/scripts/setup-libtorch.sh");
const ONNX_SETUP: &str = include_str!("../../core/diffusion-model/scripts/setup-onnxruntime.sh");

/// Where, under the bundle, the binary and its libraries lie.
const LIB_DIR: &str = "lib/tacdiff";
const NATIVE_DIR: &str = "lib/tacdiff/native";
const MANIFEST: &str = "lib/tacdiff/MANIFEST";

/// The value of `key=VALUE` or `key="VALUE"` in a shell script, if set there.
fn pin(script: &str, key: &str) -> Option<String> {
    script.lines().find_map(|l| {
        let v = l.trim().strip_prefix(key)?.strip_prefix('=')?;
        Some(v.trim_matches('"').to_string())
    })
}

/// How a user gets `file` back: the runtime, its PyPI wheel and the script that installs it.
fn source_of(file: &str) -> String {
    let v = |script: &str, key: &str| pin(script, key).unwrap_or_else(|| "?".into());
    if file.starts_with("libmujoco") {
        format!("MuJoCo: PyPI wheel mujoco=={}, installed by .ci/setup-mujoco.sh", v(MUJOCO_SETUP, "VERSION"))
    } else if file.starts_with("libonnxruntime") {
        format!(
            "ONNX Runtime: PyPI wheel onnxruntime=={}, installed by core/diffusion-model/scripts/setup-onnxruntime.sh",
            v(ONNX_SETUP, "want_ort")
        )
    } else {
        format!(
            "libtorch and the libraries it links: PyPI wheels torch=={} and nvidia-cuda-runtime, nvidia-cuda-cupti, \
             installed by plugins/policy-torch/scripts/setup-libtorch.sh",
            v(TORCH_SETUP, "want")
        )
    }
}

/// Whether a mapped library belongs to the operating system (libc, libstdc++, ...): those are not
/// bundled, as for any other program of this system.
fn is_system(path: &Path) -> bool {
    ["/lib/", "/lib64/", "/usr/lib/", "/usr/lib64/", "/usr/local/lib/"].iter().any(|d| path.starts_with(d))
}

/// The shared libraries mapped into this process that do not belong to the system, from
/// `/proc/self/maps`: what the loader actually resolved, not guessed file names.
fn loaded_libraries() -> anyhow::Result<Vec<PathBuf>> {
    let maps = fs::read_to_string("/proc/self/maps").map_err(|e| anyhow::anyhow!("/proc/self/maps: {e}"))?;
    let exe = std::env::current_exe().ok();
    let mut out: Vec<PathBuf> = Vec::new();
    for line in maps.lines() {
        // address perms offset dev inode path
        let Some(path) = line.split_whitespace().nth(5) else { continue };
        let p = PathBuf::from(path);
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let shared = name.ends_with(".so") || name.contains(".so.");
        if !shared || !p.is_absolute() || is_system(&p) || Some(&p) == exe.as_ref() || out.contains(&p) {
            continue;
        }
        out.push(p);
    }
    Ok(out)
}

/// A hard link when DIR is on the same file system (instant, no space), else a copy.
fn place(from: &Path, to: &Path) -> anyhow::Result<()> {
    if fs::hard_link(from, to).is_ok() {
        return Ok(());
    }
    fs::copy(from, to)
        .map(|_| ())
        .map_err(|e| anyhow::anyhow!("copying {} to {}: {e}", from.display(), to.display()))
}

fn launcher() -> String {
    format!(
        r#"#!/bin/sh
# tacdiff launcher, written by `tacdiff bundle`. It runs the bundled binary with the bundled
# native libraries (listed in {MANIFEST}) ahead of the build-time RUNPATH, so the bundle
# works wherever it is moved. Do not edit: make a new bundle instead.
self=$(readlink -f "$0")
root=$(cd "$(dirname "$self")/.." && pwd)
lib="$root/{LIB_DIR}"
missing=0
while IFS='	' read -r file source; do
    [ -n "$file" ] || continue
    if [ ! -e "$lib/native/$file" ]; then
        echo "tacdiff: missing native library $lib/native/$file" >&2
        echo "  it comes from $source" >&2
        missing=1
    fi
done < "$lib/MANIFEST"
if [ "$missing" -ne 0 ]; then
    echo "tacdiff: this bundle is incomplete; in a tacdiff checkout run .ci/setup, then" >&2
    echo "  cargo run --release -- bundle --out $root --force" >&2
    exit 127
fi
export LD_LIBRARY_PATH="$lib/native${{LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}}"
for f in "$lib"/native/libonnxruntime.so*; do
    [ -e "$f" ] && [ -z "${{ORT_DYLIB_PATH:-}}" ] && export ORT_DYLIB_PATH="$f"
done
exec "$lib/tacdiff" "$@"
"#
    )
}

/// Writes the bundle into `out` (refusing a non-empty folder unless `force`).
pub fn run(out: &Path, force: bool) -> anyhow::Result<ExitCode> {
    if out.exists() && fs::read_dir(out).map(|mut d| d.next().is_some()).unwrap_or(true) {
        if !force {
            return Err(anyhow::anyhow!(
                "{} exists and is not empty; pick another folder or pass --force to replace a bundle there",
                out.display()
            ));
        }
        if !out.join(MANIFEST).is_file() {
            return Err(anyhow::anyhow!(
                "{} is not a tacdiff bundle (no {MANIFEST}); not replacing it",
                out.display()
            ));
        }
        fs::remove_dir_all(out).with_context(|| out.display().to_string())?;
    }
    let mut libs = loaded_libraries()?;
    // ONNX Runtime is opened only when an ONNX policy is made; bundle the one the policy would use.
    match tacdiff_policy_onnx::find_library(None) {
        Ok(p) => {
            let p = p.canonicalize().unwrap_or(p);
            if !libs.contains(&p) {
                libs.push(p);
            }
        }
        Err(e) => eprintln!(
            "warning: no ONNX Runtime to bundle ({e}); the onnx backend will not run from the bundle"
        ),
    }
    let native = out.join(NATIVE_DIR);
    fs::create_dir_all(&native).with_context(|| native.display().to_string())?;
    let exe = std::env::current_exe().map_err(|e| anyhow::anyhow!("the running binary: {e}"))?;
    place(&exe, &out.join(LIB_DIR).join("tacdiff"))?;
    let mut manifest = String::new();
    let mut bytes = fs::metadata(&exe).map(|m| m.len()).unwrap_or(0);
    let mut names: Vec<String> = Vec::new();
    for lib in &libs {
        let Some(name) = lib.file_name().and_then(|n| n.to_str()).map(str::to_string) else { continue };
        if names.contains(&name) {
            return Err(anyhow::anyhow!(
                "two loaded libraries are named {name}; cannot flatten them into one folder"
            ));
        }
        place(lib, &native.join(&name))?;
        bytes += fs::metadata(lib).map(|m| m.len()).unwrap_or(0);
        manifest.push_str(&format!("{name}\t{}\n", source_of(&name)));
        names.push(name);
    }
    fs::write(out.join(MANIFEST), manifest).map_err(|e| anyhow::anyhow!("{MANIFEST}: {e}"))?;
    let bin = out.join("bin");
    fs::create_dir_all(&bin).with_context(|| bin.display().to_string())?;
    let launcher_path = bin.join("tacdiff");
    let mut f = fs::File::create(&launcher_path).with_context(|| launcher_path.display().to_string())?;
    f.write_all(launcher().as_bytes()).with_context(|| launcher_path.display().to_string())?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        fs::set_permissions(&launcher_path, fs::Permissions::from_mode(0o755))
            .with_context(|| launcher_path.display().to_string())?;
    }
    println!(
        "bundle in {}: the binary and {} native libraries, {:.0} MB (hard links where the file system allows)",
        out.display(),
        names.len(),
        bytes as f64 / 1e6
    );
    for n in &names {
        println!("  {n}");
    }
    println!(
        "run it as {}; Rerun recordings (--rerun) also need rerun-sdk: see doc/install.md",
        launcher_path.display()
    );
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pins_come_from_the_setup_scripts() {
        for (script, key) in [(MUJOCO_SETUP, "VERSION"), (TORCH_SETUP, "want"), (ONNX_SETUP, "want_ort")] {
            let v = pin(script, key).unwrap_or_default();
            assert!(
                v.split('.').count() == 3 && v.split('.').all(|p| p.parse::<u32>().is_ok()),
                "{key}: {v:?}"
            );
        }
        assert!(source_of("libmujoco.so.3.17.0").contains("mujoco=="));
        assert!(source_of("libonnxruntime.so.1.31.1").contains("onnxruntime=="));
        assert!(source_of("libc10.so").contains("torch=="));
        assert!(is_system(Path::new("/usr/lib/x86_64-linux-gnu/libstdc++.so.6")));
        assert!(!is_system(Path::new("/work/x/.runtime/mujoco/lib/libmujoco.so.3.17.0")));
    }
}
