//! A candidate whose evaluation fails stops the optimisation with the cause, instead of being
//! scored as a failed trial.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use tacdiff_core::plugin::{PluginSource, Registry};
use tacdiff_experiment::{Settings, Space, optimise};

fn full_registry() -> Registry {
    let mut r = Registry::new();
    r.add_filter(Arc::new(tacdiff_filter_ds::DynamicSystemFilterFactory), PluginSource::BuiltIn);
    r.add_filter(Arc::new(tacdiff_filter_hold::HoldFilterFactory), PluginSource::BuiltIn);
    r.add_driver(Arc::new(tacdiff_driver_point_mass::PointMassFactory), PluginSource::BuiltIn);
    for f in tacdiff_skills::factories() {
        r.add_primitive(f, PluginSource::BuiltIn);
    }
    r
}

#[test]
fn a_failed_evaluation_is_an_error_naming_its_cause() {
    let task_file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../trees/tasks/point-mass-expert.yaml");
    let mut registry = full_registry();
    let task = tacdiff_core::task::load_task(&task_file, &[], &mut registry).expect("task loads");
    let space = Space::for_task(&task).expect("a space");
    let settings = Settings {
        generations: 3,
        population: 4,
        seeds: 1,
        base_seed: 1000,
        jobs: 1,
        sigma: 0.15,
        optimiser_seed: 1,
    };
    // The starting point is evaluated with every plugin; the candidates find none.
    let calls = AtomicUsize::new(0);
    let factory =
        || if calls.fetch_add(1, Ordering::Relaxed) == 0 { full_registry() } else { Registry::new() };
    let mut generations = 0;
    let r = optimise(&task, &space, &settings, &factory, &|| {}, &mut |_| generations += 1);
    let e = r.err().map(|e| e.to_string()).unwrap_or_default();
    assert!(e.starts_with("evaluating the candidate {"), "{e}");
    assert!(e.contains("unknown primitive `approach`"), "{e}");
    assert_eq!(generations, 0, "no generation may be reported after a failed evaluation");
}
