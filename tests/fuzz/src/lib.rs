//! Fuzz targets for every input parser of tacdiff, one function per target. Each takes the raw
//! bytes of one input and returns the parser's verdict; none may panic, hang or allocate without
//! bound for any input. The libFuzzer harness (`libfuzzer/`, nightly) and the corpus replay test
//! (`tests/replay.rs`, stable) both call these functions.
//!
//! Loaders that read files get the bytes written into a scratch copy of the repository's trees
//! and objects (made once per process under the system temp folder), so that an input's relative
//! references (`tree: ../expert-insertion.yaml`, `subtree: approach-contact.yaml`) resolve.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};
use tacdiff_core::plugin::{PluginSource, Registry};

/// What a target reports for an input it rejects (rejecting is fine; panicking is not).
pub type Verdict = Result<(), String>;

/// A fuzz target.
pub type Target = fn(&[u8]) -> Verdict;

/// Every target by name, as the corpora under `corpus/<name>/` are named.
pub const TARGETS: &[(&str, Target)] = &[
    ("task_yaml", task_yaml),
    ("tree_yaml", tree_yaml),
    ("object_yaml", object_yaml),
    ("rhai_script", rhai_script),
    ("model_safetensors", model_safetensors),
    ("onnx_model", onnx_model),
    ("dataset", dataset),
    ("remote_observation", remote_observation),
    ("remote_action", remote_action),
];

/// The built-in plugins the task and tree loaders consult (parameter specs only; nothing is
/// started). As `src/registry.rs` of the binary, less the ONNX Runtime and libtorch backends (no
/// repository task uses them, and their runtimes are not linked here) and plugin discovery.
pub fn registry() -> Registry {
    let mut r = Registry::new();
    r.add_filter(Arc::new(tacdiff_filter_ds::DynamicSystemFilterFactory), PluginSource::BuiltIn);
    r.add_filter(Arc::new(tacdiff_filter_hold::HoldFilterFactory), PluginSource::BuiltIn);
    r.add_driver(Arc::new(tacdiff_driver_point_mass::PointMassFactory), PluginSource::BuiltIn);
    r.add_driver(Arc::new(tacdiff_driver_mujoco::MujocoDriverFactory::new()), PluginSource::BuiltIn);
    r.add_policy(Arc::new(tacdiff_policy_native::NativeFactory), PluginSource::BuiltIn);
    r.add_policy(Arc::new(tacdiff_policy_expert::ExpertPolicyFactory), PluginSource::BuiltIn);
    for f in tacdiff_skills::factories() {
        r.add_primitive(f, PluginSource::BuiltIn);
    }
    r
}

/// The repository files a task or tree may refer to, by path inside the scratch copy.
const FIXED_FILES: &[(&str, &str)] = &[
    ("trees/approach-contact.yaml", include_str!("../../../trees/approach-contact.yaml")),
    (
        "trees/diffusion-aligned-insertion.yaml",
        include_str!("../../../trees/diffusion-aligned-insertion.yaml"),
    ),
    (
        "trees/diffusion-aligned-key-insertion.yaml",
        include_str!("../../../trees/diffusion-aligned-key-insertion.yaml"),
    ),
    ("trees/diffusion-insertion.yaml", include_str!("../../../trees/diffusion-insertion.yaml")),
    ("trees/expert-insertion-tuned.yaml", include_str!("../../../trees/expert-insertion-tuned.yaml")),
    ("trees/expert-insertion.yaml", include_str!("../../../trees/expert-insertion.yaml")),
    ("trees/key-insertion.yaml", include_str!("../../../trees/key-insertion.yaml")),
    ("trees/objects/cuboid.yaml", include_str!("../../../trees/objects/cuboid.yaml")),
    ("trees/objects/cyl-l.yaml", include_str!("../../../trees/objects/cyl-l.yaml")),
    ("trees/objects/cyl-s.yaml", include_str!("../../../trees/objects/cyl-s.yaml")),
    ("trees/objects/key.yaml", include_str!("../../../trees/objects/key.yaml")),
    ("trees/objects/prism.yaml", include_str!("../../../trees/objects/prism.yaml")),
    ("trees/ok-tree.yaml", include_str!("../../bad-input/ok-tree.yaml")),
    ("trees/tasks/ok-tree.yaml", include_str!("../../bad-input/ok-tree.yaml")),
    ("trees/broken.rhai", include_str!("../../bad-input/broken.rhai")),
    ("trees/no-tick.rhai", include_str!("../../bad-input/no-tick.rhai")),
    ("trees/prim.rhai", PRIM_RHAI),
    ("trees/tasks/prim.rhai", PRIM_RHAI),
];

/// A valid script primitive, for trees that name `file: prim.rhai`.
pub const PRIM_RHAI: &str = "fn start(p) { }\nfn tick(p) {\n    if p.elapsed > 0.5 { #{ status: \"success\" } } else { #{ wrench: [0.0, 0.0, p.push_n ?? 1.0, 0.0, 0.0, 0.0] } }\n}\n";

/// The scratch root (made once per process).
fn scratch() -> Result<&'static Path, String> {
    static ROOT: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    ROOT.get_or_init(|| {
        let root = std::env::temp_dir().join(format!("tacdiff-fuzz-{}", std::process::id()));
        for (rel, text) in FIXED_FILES {
            let p = root.join(rel);
            if let Some(dir) = p.parent() {
                std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
            }
            std::fs::write(&p, text).map_err(|e| format!("{}: {e}", p.display()))?;
        }
        Ok(root)
    })
    .as_ref()
    .map(PathBuf::as_path)
    .map_err(Clone::clone)
}

/// A file name no other call (thread) of this process uses.
fn unique(stem: &str, ext: &str) -> String {
    static N: AtomicU64 = AtomicU64::new(0);
    format!("{stem}-{}.{ext}", N.fetch_add(1, Ordering::Relaxed))
}

/// A file written for one call, removed when dropped.
struct Scratch(PathBuf);

impl Scratch {
    fn write(path: PathBuf, data: &[u8]) -> Result<Self, String> {
        std::fs::write(&path, data).map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(Self(path))
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if self.0.is_dir() {
            let _ = std::fs::remove_dir_all(&self.0);
        } else {
            let _ = std::fs::remove_file(&self.0);
        }
    }
}

/// A task file: `tacdiff_core::task::load_task` on the bytes, written as
/// `trees/tasks/<name>.yaml` beside the repository's tasks.
pub fn task_yaml(data: &[u8]) -> Verdict {
    let root = scratch()?;
    let file = Scratch::write(root.join("trees/tasks").join(unique("fuzz-task", "yaml")), data)?;
    let mut registry = registry();
    tacdiff_core::task::load_task(&file.0, &[], &mut registry).map(|_| ()).map_err(|d| d.to_string())
}

/// A tree file: `tacdiff_core::tree::load_tree` on the bytes, written as `trees/<name>.yaml`
/// beside the repository's trees, then built into a runtime as a task load does.
pub fn tree_yaml(data: &[u8]) -> Verdict {
    use tacdiff_core::params::ExprContext;
    use tacdiff_core::script::{ScriptEngine, ScriptLimits, Signals};
    let root = scratch()?;
    let file = Scratch::write(root.join("trees").join(unique("fuzz-tree", "yaml")), data)?;
    let registry = registry();
    let engine = ScriptEngine::new(Arc::new(Signals::default()), ScriptLimits::default());
    let expr = ExprContext { engine: &engine, vars: None };
    let def = tacdiff_core::tree::load_tree(&file.0, &registry, &expr).map_err(|d| d.to_string())?;
    tacdiff_core::tree::TreeRuntime::build(def, &registry, &engine).map(|_| ()).map_err(|d| d.to_string())
}

/// A datagram `tacdiff serve` receives from the network: an observation as text or `end`
/// (`tacdiff_policy_remote::codec::decode_observation`).
pub fn remote_observation(data: &[u8]) -> Verdict {
    tacdiff_policy_remote::codec::decode_observation(data).map(|_| ()).map_err(|e| e.to_string())
}

/// A datagram the `remote` backend receives from the network: a 34-byte action
/// (`tacdiff_policy_remote::codec::decode_action`).
pub fn remote_action(data: &[u8]) -> Verdict {
    tacdiff_policy_remote::codec::decode_action(data).map(|_| ()).map_err(|e| e.to_string())
}

/// An object file: the MuJoCo driver's `ObjectSpec::from_yaml`, then the geometry the scene
/// generator derives from it (no MuJoCo model is built).
pub fn object_yaml(data: &[u8]) -> Verdict {
    let text = std::str::from_utf8(data).map_err(|e| e.to_string())?;
    let spec = tacdiff_driver_mujoco::ObjectSpec::from_yaml(text, "<fuzz>").map_err(|e| e.to_string())?;
    let _ = (spec.min_width(), spec.is_round(), spec.outer_radius(), spec.area(), spec.peg_mass());
    let samples = spec.profile_samples();
    let _ = spec.outside_hole(0.0, 0.0);
    if let Some([x, y]) = samples.first() {
        let _ = spec.outside_hole(*x, *y);
    }
    Ok(())
}

/// A Rhai script: compiled and checked as a tree condition, evaluated as a parameter expression,
/// and loaded, started and ticked as a script primitive, all with the default `ScriptLimits`.
pub fn rhai_script(data: &[u8]) -> Verdict {
    use tacdiff_core::script::{Condition, ScriptEngine, ScriptLimits, ScriptOrigin, SignalValues, Signals};

    let signals = Arc::new(Signals::default());
    let obs = [0.5; 18];
    signals.publish(&SignalValues {
        time_s: 0.25,
        depth_m: 0.01,
        observation: Some(&obs),
        hole_position: [0.0, 0.0, 0.01],
    });
    let engine = ScriptEngine::new(signals, ScriptLimits::default());
    let origin = ScriptOrigin { file: "<fuzz>".into(), line: 1, col: 1 };
    let mut verdicts = Vec::new();
    if let Ok(text) = std::str::from_utf8(data) {
        match Condition::compile(&engine, text, origin.clone()) {
            Ok(mut c) => verdicts.push(c.check().map(|_| ()).map_err(|e| e.to_string())),
            Err(e) => verdicts.push(Err(e.to_string())),
        }
        let vars = [("push_n".to_string(), 5.0)].into_iter().collect();
        verdicts.push(engine.eval_constant(text, &vars, &origin).map(|_| ()).map_err(|e| e.to_string()));
    }
    verdicts.push(script_primitive(&engine, data));
    verdicts.into_iter().collect()
}

/// Loads `data` as a script primitive, starts it and ticks it three times.
fn script_primitive(engine: &tacdiff_core::script::ScriptEngine, data: &[u8]) -> Verdict {
    use tacdiff_core::command::Command;
    use tacdiff_core::observation::Observation;
    use tacdiff_core::primitive::{Primitive, TickContext};
    use tacdiff_core::primitive::{ScriptPrimitive, ScriptPrimitiveSpec};
    use tacdiff_core::robot::RobotState;
    use tacdiff_core::spatial::Pose;

    let root = scratch()?;
    let file = Scratch::write(root.join("trees").join(unique("fuzz-script", "rhai")), data)?;
    let mut params = rhai::Map::new();
    params.insert("push_n".into(), rhai::Dynamic::from_float(5.0));
    params.insert("stiffness".into(), rhai::Dynamic::from_array(vec![rhai::Dynamic::from_float(1.0); 6]));
    let mut prim = match ScriptPrimitive::load(engine, ScriptPrimitiveSpec { file: &file.0, params }) {
        Ok(p) => p,
        Err(e) => return Err(e.to_string()),
    };
    let state = RobotState::default();
    let observation = Observation::default();
    let hole = Pose::identity();
    let mut cmd = Command::hold(Pose::identity());
    for k in 0..3 {
        let ctx = TickContext {
            time_s: f64::from(k) * 1e-3,
            dt_s: 1e-3,
            state: &state,
            observation: &observation,
            hole: &hole,
            depth_m: 0.0,
        };
        if k == 0 {
            prim.start(&ctx).map_err(|e| e.to_string())?;
        }
        prim.tick(&ctx, &mut cmd).map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Splits a two-part input: a little-endian u16 length, then that many bytes, then the rest.
fn split2(data: &[u8]) -> (&[u8], &[u8]) {
    match data {
        [a, b, rest @ ..] => {
            let n = usize::from(u16::from_le_bytes([*a, *b])).min(rest.len());
            rest.split_at(n)
        }
        _ => (&[], data),
    }
}

/// Frames a two-part input for [`split2`] (the seed generator's side).
pub fn join2(first: &[u8], rest: &[u8]) -> Vec<u8> {
    let n = u16::try_from(first.len()).unwrap_or(u16::MAX);
    let mut out = n.to_le_bytes().to_vec();
    out.extend_from_slice(&first[..usize::from(n)]);
    out.extend_from_slice(rest);
    out
}

/// A diffusion model: `model.json` and `model.safetensors` (framed as by [`join2`]; an empty
/// config part means no `model.json`, so the config in the safetensors metadata is used), loaded
/// as `Model::load` does, then one forward call of the network.
pub fn model_safetensors(data: &[u8]) -> Verdict {
    use tacdiff_diffusion_model::Model;
    let (json, weights) = split2(data);
    let json = std::str::from_utf8(json).map_err(|e| e.to_string())?;
    let config = (!json.is_empty()).then_some((json, "<fuzz>/model.json"));
    let model = Model::from_safetensors_bytes(weights, config, "<fuzz>/model.safetensors")
        .map_err(|e| e.to_string())?;
    let c = &model.config;
    let obs = vec![0.1_f32; c.input_width()];
    let y = vec![0.0_f32; c.action_dim];
    model.check_input(&obs).map_err(|e| e.to_string())?;
    let out = model.forward(&obs, &y, 0.5);
    if out.len() != c.action_dim {
        return Err(format!("forward gave {} values for action_dim {}", out.len(), c.action_dim));
    }
    Ok(())
}

/// An ONNX graph: `tacdiff_diffusion_model::onnx::import` (the project's own protobuf reading of
/// the released sampler graphs; ONNX Runtime is not involved).
pub fn onnx_model(data: &[u8]) -> Verdict {
    let root = scratch()?;
    let file = Scratch::write(root.join(unique("fuzz-model", "onnx")), data)?;
    tacdiff_diffusion_model::onnx::import(&file.0).map(|_| ()).map_err(|e| e.to_string())
}

/// The files of the tiny template dataset (`data/dataset/`, written by the seed generator).
pub const DATASET_FILES: [(&str, &[u8]); 4] = [
    ("meta/info.json", include_bytes!("../data/dataset/meta/info.json")),
    ("meta/tasks.parquet", include_bytes!("../data/dataset/meta/tasks.parquet")),
    (
        "meta/episodes/chunk-000/file-000.parquet",
        include_bytes!("../data/dataset/meta/episodes/chunk-000/file-000.parquet"),
    ),
    ("data/chunk-000/file-000.parquet", include_bytes!("../data/dataset/data/chunk-000/file-000.parquet")),
];

/// Frames a dataset input: which file of [`DATASET_FILES`] the bytes replace, then the bytes.
pub fn dataset_input(which: usize, bytes: &[u8]) -> Vec<u8> {
    let mut out = vec![u8::try_from(which % DATASET_FILES.len()).unwrap_or(0)];
    out.extend_from_slice(bytes);
    out
}

/// A LeRobot v3.0 dataset: the first byte picks which of its four files (`info.json`, the tasks,
/// episodes or data Parquet) the rest replaces in a copy of the template dataset; then
/// `read_summary` and `read_episode` of its first episodes, as `tacdiff dataset` and `plot` do.
pub fn dataset(data: &[u8]) -> Verdict {
    let Some((which, bytes)) = data.split_first() else { return Err("empty input".into()) };
    let which = usize::from(*which) % DATASET_FILES.len();
    let root = scratch()?;
    let dir = Scratch(root.join(unique("fuzz-dataset", "d")));
    for (i, (rel, fixed)) in DATASET_FILES.iter().enumerate() {
        let p = dir.0.join(rel);
        if let Some(parent) = p.parent() {
            std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
        }
        std::fs::write(&p, if i == which { bytes } else { fixed })
            .map_err(|e| format!("{}: {e}", p.display()))?;
    }
    let summary = tacdiff_recorder::read_summary(&dir.0).map_err(|e| e.to_string())?;
    let mut verdicts = Vec::new();
    for ep in summary.episodes.iter().take(3) {
        verdicts.push(
            tacdiff_recorder::read_episode(&dir.0, ep.episode_index).map(|_| ()).map_err(|e| e.to_string()),
        );
    }
    verdicts.into_iter().collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use tacdiff_core::script::{ScriptEngine, ScriptLimits, Signals};

    #[test]
    fn the_seed_primitive_runs_and_the_repository_files_load() {
        let engine = ScriptEngine::new(Arc::new(Signals::default()), ScriptLimits::default());
        assert_eq!(script_primitive(&engine, PRIM_RHAI.as_bytes()), Ok(()));
        assert!(script_primitive(&engine, b"fn start(p) { }").is_err());
        let task = include_bytes!("../../../trees/tasks/point-mass-expert.yaml");
        assert_eq!(task_yaml(task), Ok(()));
        assert_eq!(tree_yaml(include_bytes!("../../../trees/expert-insertion.yaml")), Ok(()));
        assert_eq!(object_yaml(include_bytes!("../../../trees/objects/key.yaml")), Ok(()));
        assert!(task_yaml(b"tree: [").is_err());
    }
}
