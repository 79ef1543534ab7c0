//! The `expert` backend behind `policy_insert` in the MuJoCo simulation of the Cuboid.

use std::path::PathBuf;
use std::sync::Arc;
use tacdiff_core::plugin::{PluginSource, Registry};
use tacdiff_core::task::{Override, load_task};

fn registry() -> Registry {
    let mut r = Registry::new();
    r.add_filter(Arc::new(tacdiff_filter_ds::DynamicSystemFilterFactory), PluginSource::BuiltIn);
    r.add_driver(Arc::new(tacdiff_driver_mujoco::MujocoDriverFactory::new()), PluginSource::BuiltIn);
    r.add_policy(Arc::new(tacdiff_policy_expert::ExpertPolicyFactory), PluginSource::BuiltIn);
    for f in tacdiff_skills::factories() {
        r.add_primitive(f, PluginSource::BuiltIn);
    }
    r
}

fn task_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../trees/tasks/cuboid-policy-expert.yaml")
}

#[test]
fn policy_insert_with_the_expert_backend_inserts_the_cuboid() {
    let mut reg = registry();
    // The hole where the robot believes it is: this checks the backend's wiring and its push
    // law end to end (the perturbed-hole success rate is reported by `tacdiff run`).
    let overrides = [
        Override::parse("driver.params.hole_offset_xy_m=0").expect("override"),
        Override::parse("driver.params.hole_yaw_rad=0").expect("override"),
    ];
    let task = load_task(&task_path(), &overrides, &mut reg).expect("task loads");
    let mut exec = task.build_executor(&reg, false).expect("executor");
    let o = exec.run_trial(0).expect("trial runs");
    assert!(o.inferences > 100, "the policy ran {} times", o.inferences);
    assert!(o.success, "not inserted: {:?} at depth {:.4} m after {:.2} s", o.reason, o.depth_m, o.time_s);
}
