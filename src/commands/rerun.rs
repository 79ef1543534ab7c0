//! Rerun recordings of trials (`tacdiff run --rerun`) and dataset episodes (`tacdiff dataset
//! view`), written through Rerun's own Python SDK.
//!
//! Measured for issue 16: the `rerun` crate's SDK is about 400 crates and 25 minutes to build on
//! this project's two cores, more than CI can carry. So nothing of Rerun is compiled in: tacdiff
//! writes the per-tick CSV it already writes for `--trace` and a JSON of what a CSV cannot hold
//! (the object's geometry, the true hole, the tree's node status changes), and hands both to
//! `src/rerun/to_rrd.py` (embedded here) under the `rerun-sdk` venv that
//! `src/rerun/setup-rerun-sdk.sh` makes. All of it runs after the trial: the 1 kHz loop only fills
//! its preallocated trace.

use anyhow::Context;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use tacdiff_driver_mujoco::ObjectSpec;
use tacdiff_driver_mujoco::object::{Profile, prism_vertices};

/// The converter, fed to the venv's Python on stdin.
const SCRIPT: &str = include_str!("../rerun/to_rrd.py");

/// The `rerun-sdk` version the setup script installs (the viewer that opens the files).
pub const SDK_VERSION: &str = "0.36.3";

/// Segments of the polygon that draws a cylinder (the viewer's, not the simulator's ring).
const CIRCLE_SEGMENTS: usize = 64;

/// Where a recording goes.
#[derive(Clone, Debug)]
pub enum Sink {
    /// An .rrd file.
    File(PathBuf),
    /// A running viewer, as a gRPC URL.
    Connect(String),
}

impl Sink {
    /// `--rerun FILE` or `--rerun-connect ADDR`, whichever is given (clap keeps them exclusive).
    pub fn from_flags(file: Option<PathBuf>, connect: Option<String>) -> Option<Self> {
        file.map(Sink::File).or_else(|| connect.map(|a| Sink::Connect(viewer_url(&a))))
    }

    /// This sink for one of several trials: `run.rrd` becomes `run-seed-7.rrd`.
    pub fn for_seed(&self, seed: u64, several: bool) -> Self {
        match self {
            Sink::File(p) if several => {
                let stem = p.file_stem().map_or_else(|| "run".into(), |s| s.to_string_lossy().into_owned());
                let ext = p.extension().map_or_else(|| "rrd".into(), |s| s.to_string_lossy().into_owned());
                Sink::File(p.with_file_name(format!("{stem}-seed-{seed}.{ext}")))
            }
            other => other.clone(),
        }
    }

    fn describe(&self) -> String {
        match self {
            Sink::File(p) => p.display().to_string(),
            Sink::Connect(u) => u.clone(),
        }
    }
}

/// `HOST:PORT` as the viewer's gRPC proxy URL; a full `rerun+http://` URL as it is.
pub fn viewer_url(addr: &str) -> String {
    if addr.contains("://") { addr.to_string() } else { format!("rerun+http://{addr}/proxy") }
}

fn python_candidates() -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Some(p) = std::env::var_os("TACDIFF_RERUN_PYTHON").filter(|p| !p.is_empty()) {
        out.push(PathBuf::from(p));
        return out;
    }
    if let Ok(cwd) = std::env::current_dir() {
        out.push(cwd.join(".runtime/rerun/venv/bin/python"));
    }
    out.push(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".runtime/rerun/venv/bin/python"));
    out
}

/// The Python with `rerun-sdk`: TACDIFF_RERUN_PYTHON, else `.runtime/rerun/venv` under the
/// current folder or the source tree. Checked before any trial runs.
pub fn find_python() -> anyhow::Result<PathBuf> {
    let tried = python_candidates();
    if let Some(p) = tried.iter().find(|p| p.is_file()) {
        return Ok(p.clone());
    }
    let list: Vec<String> = tried.iter().map(|p| p.display().to_string()).collect();
    Err(anyhow::anyhow!(
        "Rerun recordings need Rerun's Python SDK (rerun-sdk {SDK_VERSION}), and no Python for it was found \
         (tried {}); run `src/rerun/setup-rerun-sdk.sh` (or `.ci/setup`) in the tacdiff checkout, or set \
         TACDIFF_RERUN_PYTHON to a Python that has rerun-sdk",
        list.join(", ")
    ))
}

/// A stamp for recording ids: the viewer merges recordings of one id, so two runs of the same
/// seed must not share one. Milliseconds since the Unix epoch.
pub fn run_stamp() -> String {
    let ms = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_millis());
    format!("{ms}")
}

/// A folder of its own for one recording's inputs, removed when dropped.
pub struct Scratch(pub PathBuf);

impl Scratch {
    /// Creates `tacdiff-rerun-PID-TAG` in the temporary folder.
    pub fn new(tag: &str) -> anyhow::Result<Self> {
        let dir = std::env::temp_dir().join(format!("tacdiff-rerun-{}-{tag}", std::process::id()));
        std::fs::create_dir_all(&dir).with_context(|| dir.display().to_string())?;
        Ok(Self(dir))
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs the converter on a CSV and its JSON. Its stdout (one line per recording) is passed on.
pub fn convert(
    python: &Path,
    csv: &Path,
    meta: &serde_json::Value,
    sink: &Sink,
    scratch: &Scratch,
) -> anyhow::Result<String> {
    let meta_path = scratch.0.join("meta.json");
    let text = serde_json::to_string(meta)?;
    std::fs::write(&meta_path, text).with_context(|| meta_path.display().to_string())?;
    if let Sink::File(p) = sink
        && let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty())
    {
        std::fs::create_dir_all(dir).with_context(|| dir.display().to_string())?;
    }
    let mut cmd = Command::new(python);
    cmd.arg("-").arg("--trace").arg(csv).arg("--meta").arg(&meta_path);
    match sink {
        Sink::File(p) => cmd.arg("--out").arg(p),
        Sink::Connect(u) => cmd.arg("--connect").arg(u),
    };
    let mut child = cmd
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| anyhow::anyhow!("cannot start {}: {e}", python.display()))?;
    if let Some(mut stdin) = child.stdin.take() {
        stdin.write_all(SCRIPT.as_bytes()).with_context(|| python.display().to_string())?;
    }
    let out = child.wait_with_output().with_context(|| python.display().to_string())?;
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        let why = stderr.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("no message");
        return Err(anyhow::anyhow!("the Rerun recording {} was not written: {why}", sink.describe()));
    }
    Ok(String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// A profile as convex polygons in the peg's x-y plane [m], each grown outward by `grow`.
fn pieces(profile: &Profile, grow: f64) -> Vec<Vec<[f64; 2]>> {
    let rect = |r: [f64; 4]| {
        vec![
            [r[0] - grow, r[1] - grow],
            [r[2] + grow, r[1] - grow],
            [r[2] + grow, r[3] + grow],
            [r[0] - grow, r[3] + grow],
        ]
    };
    match profile {
        Profile::Box { size_x_m, size_y_m } => {
            vec![rect([-0.5 * size_x_m, -0.5 * size_y_m, 0.5 * size_x_m, 0.5 * size_y_m])]
        }
        Profile::Cylinder { diameter_m, .. } => {
            let r = 0.5 * diameter_m + grow;
            vec![
                (0..CIRCLE_SEGMENTS)
                    .map(|k| {
                        let a = std::f64::consts::TAU * k as f64 / CIRCLE_SEGMENTS as f64;
                        [r * a.cos(), r * a.sin()]
                    })
                    .collect(),
            ]
        }
        Profile::Prism { sides, side_m } => vec![prism_vertices(*sides, *side_m, grow)],
        Profile::Key { rects } => rects.iter().map(|r| rect(*r)).collect(),
    }
}

/// The peg (its cross-section) and the hole (grown by half the clearance) for the 3D view.
pub fn object_json(spec: &ObjectSpec) -> serde_json::Value {
    serde_json::json!({
        "name": spec.name,
        "length_m": spec.length_m,
        "hole_depth_m": spec.hole_depth_m,
        "clearance_m": spec.clearance_m,
        "wall_m": spec.wall_m,
        "peg": pieces(&spec.profile, 0.0),
        "hole": pieces(&spec.profile, 0.5 * spec.clearance_m),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn several_trials_get_the_seed_in_the_file_name() {
        let s = Sink::File(PathBuf::from("out/run.rrd"));
        match s.for_seed(7, true) {
            Sink::File(p) => assert_eq!(p, PathBuf::from("out/run-seed-7.rrd")),
            Sink::Connect(_) => panic!("a file stays a file"),
        }
        match s.for_seed(7, false) {
            Sink::File(p) => assert_eq!(p, PathBuf::from("out/run.rrd")),
            Sink::Connect(_) => panic!("a file stays a file"),
        }
        assert_eq!(viewer_url("127.0.0.1:9876"), "rerun+http://127.0.0.1:9876/proxy");
        assert_eq!(viewer_url("rerun+http://h:1/proxy"), "rerun+http://h:1/proxy");
    }

    #[test]
    fn a_key_is_one_rectangle_per_blade_part_and_the_hole_is_grown() {
        let spec =
            ObjectSpec::from_file(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("trees/objects/key.yaml"))
                .expect("key object");
        let v = object_json(&spec);
        assert_eq!(v["peg"].as_array().map(Vec::len), Some(3));
        let peg_x0 = v["peg"][0][0][0].as_f64().unwrap_or(f64::NAN);
        let hole_x0 = v["hole"][0][0][0].as_f64().unwrap_or(f64::NAN);
        assert!((peg_x0 - hole_x0 - 0.5 * spec.clearance_m).abs() < 1e-12, "{peg_x0} {hole_x0}");
    }
}
