//! Wires the built-in plugins into a registry: the only place that knows them all.

use std::collections::BTreeSet;
use std::sync::{Arc, Mutex};
use tacdiff_core::plugin::{PluginError, PluginSource, Registry};

/// Every built-in plugin, plus those found on `TACDIFF_PLUGIN_PATH` (each library loaded is
/// logged at info level, `-v`).
pub fn registry() -> (Registry, Vec<PluginError>) {
    let mut r = builtin();
    let mut errors = Vec::new();
    for lib in tacdiff_core::plugin::discoverable() {
        match r.load(&lib) {
            Ok(e) if first_time(&e.source) => tracing::info!(
                "loaded {} plugin `{}` (API {}) from {} (TACDIFF_PLUGIN_PATH)",
                e.kind.as_str(),
                e.name,
                e.api_version,
                e.source
            ),
            Ok(_) => {}
            Err(e) => errors.push(e),
        }
    }
    (r, errors)
}

/// Whether `source` is logged for the first time: a process may build the registry more than
/// once (the optimiser per evaluation), and one line per library is enough.
fn first_time(source: &str) -> bool {
    static SEEN: Mutex<BTreeSet<String>> = Mutex::new(BTreeSet::new());
    SEEN.lock().map_or(true, |mut s| s.insert(source.to_string()))
}

/// The built-in plugins only: no library is opened.
pub fn builtin() -> Registry {
    let mut r = Registry::new();
    r.add_filter(Arc::new(tacdiff_filter_ds::DynamicSystemFilterFactory), PluginSource::BuiltIn);
    r.add_filter(Arc::new(tacdiff_filter_hold::HoldFilterFactory), PluginSource::BuiltIn);
    r.add_driver(Arc::new(tacdiff_driver_point_mass::PointMassFactory), PluginSource::BuiltIn);
    r.add_driver(Arc::new(tacdiff_driver_mujoco::MujocoDriverFactory::new()), PluginSource::BuiltIn);
    r.add_driver(Arc::new(tacdiff_driver_franka::FrankaDriverFactory), PluginSource::BuiltIn);
    r.add_policy(Arc::new(tacdiff_policy_native::NativeFactory), PluginSource::BuiltIn);
    r.add_policy(Arc::new(tacdiff_policy_onnx::OnnxFactory), PluginSource::BuiltIn);
    r.add_policy(Arc::new(tacdiff_policy_expert::ExpertPolicyFactory), PluginSource::BuiltIn);
    r.add_policy(Arc::new(tacdiff_policy_torch::TorchFactory), PluginSource::BuiltIn);
    r.add_policy(Arc::new(tacdiff_policy_replay::ReplayFactory), PluginSource::BuiltIn);
    r.add_policy(Arc::new(tacdiff_policy_constant::ConstantFactory), PluginSource::BuiltIn);
    r.add_policy(Arc::new(tacdiff_policy_remote::RemoteFactory), PluginSource::BuiltIn);
    for f in tacdiff_skills::factories() {
        r.add_primitive(f, PluginSource::BuiltIn);
    }
    r
}
