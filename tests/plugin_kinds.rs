//! External drivers and primitives: the example crates are built here, loaded through the C ABI,
//! run in a task, and their panics, version mismatches and per-tick allocations checked.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Arc, OnceLock};
use tacdiff_core::driver::{DriverContext, RobotDriver};
use tacdiff_core::executor::EndReason;
use tacdiff_core::observation::Observation;
use tacdiff_core::params::{ParamValue, Params};
use tacdiff_core::plugin::{PluginError, PluginKind, PluginSource, Registry, load_library};
use tacdiff_core::primitive::{Status, TickContext};
use tacdiff_core::robot::{RobotModel, RobotState};
use tacdiff_core::spatial::{JointVector, Pose};
use tacdiff_core::task::{Override, load_task};

#[global_allocator]
static GLOBAL: common::alloc_count::Counting = common::alloc_count::Counting;

use common::alloc_count::allocations;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn library(target: &Path, krate: &str) -> PathBuf {
    let name = format!("{}{krate}.{}", std::env::consts::DLL_PREFIX, std::env::consts::DLL_EXTENSION);
    target.join("debug").join(name)
}

/// Builds both examples (or the driver with the wrong ABI version) into a target folder of their
/// own, so the outer `cargo test` build lock is not involved.
fn build(mismatch: bool) -> PathBuf {
    let target = root().join("target").join(if mismatch { "plugin-kinds-mismatch" } else { "plugin-kinds" });
    let mut cmd = Command::new(env!("CARGO"));
    cmd.args(["build", "-q", "--target-dir"]).arg(&target).current_dir(root());
    if mismatch {
        cmd.args(["-p", "tacdiff-example-driver", "--features", "simulate-abi-mismatch"]);
    } else {
        cmd.args(["-p", "tacdiff-example-driver", "-p", "tacdiff-example-primitive"]);
    }
    let status = cmd.status().expect("cargo runs");
    assert!(status.success(), "building the example plugins failed");
    target
}

fn examples() -> &'static (PathBuf, PathBuf) {
    static LIBS: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    LIBS.get_or_init(|| {
        let target = build(false);
        (library(&target, "tacdiff_example_driver"), library(&target, "tacdiff_example_primitive"))
    })
}

fn driver_lib() -> &'static Path {
    &examples().0
}

fn primitive_lib() -> &'static Path {
    &examples().1
}

/// The built-in primitives, as `tacdiff` registers them.
fn builtins() -> Registry {
    let mut r = Registry::new();
    for f in tacdiff_skills::factories() {
        r.add_primitive(f, PluginSource::BuiltIn);
    }
    r.add_filter(Arc::new(tacdiff_filter_hold::HoldFilterFactory), PluginSource::BuiltIn);
    r.add_filter(Arc::new(tacdiff_filter_ds::DynamicSystemFilterFactory), PluginSource::BuiltIn);
    r
}

/// The task and tree of doc/plugin-kinds.md in a scratch folder, the task's `plugins:` pointing
/// at the libraries built here, the tree edited by `tree_edit`.
fn doc_task(name: &str, tree_edit: impl Fn(String) -> String) -> PathBuf {
    let src = root().join("doc/examples/plugin-kinds");
    let dir = std::env::temp_dir().join(format!("tacdiff-kinds-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch");
    let task = std::fs::read_to_string(src.join("press-task.yaml")).expect("doc task");
    let listed = "  - ../../../target/release/libtacdiff_example_driver.so\n  - ../../../target/release/libtacdiff_example_primitive.so\n";
    assert!(task.contains(listed), "the doc task lists the release libraries");
    let task =
        task.replace(listed, &format!("  - {}\n  - {}\n", driver_lib().display(), primitive_lib().display()));
    std::fs::write(dir.join("press-task.yaml"), task).expect("write task");
    let tree = std::fs::read_to_string(src.join("press-tree.yaml")).expect("doc tree");
    std::fs::write(dir.join("press-tree.yaml"), tree_edit(tree)).expect("write tree");
    dir.join("press-task.yaml")
}

fn run(task_path: &Path, overrides: &[&str]) -> tacdiff_core::executor::TrialOutcome {
    let overrides: Vec<Override> = overrides.iter().map(|o| Override::parse(o).expect("override")).collect();
    let mut reg = builtins();
    let task = load_task(task_path, &overrides, &mut reg).unwrap_or_else(|e| panic!("task loads: {e}"));
    let mut exec = task.build_executor(&reg, false).unwrap_or_else(|e| panic!("executor builds: {e}"));
    exec.run_trial(1).expect("runs")
}

#[test]
fn both_kinds_load_with_their_declared_parameters() {
    let mut reg = Registry::new();
    let d = reg.load(driver_lib()).expect("driver loads");
    let p = reg.load(primitive_lib()).expect("primitive loads");
    assert_eq!((d.name.as_str(), d.kind), ("table_body", PluginKind::Driver));
    assert_eq!((p.name.as_str(), p.kind), ("press", PluginKind::Primitive));
    let specs = reg.params(PluginKind::Driver, "table_body").expect("driver params");
    let mass = specs.iter().find(|s| s.name == "mass_kg").expect("mass_kg");
    assert_eq!((mass.unit, mass.min, mass.max), ("kg", 0.01, 100.0));
    let specs = reg.params(PluginKind::Primitive, "press").expect("primitive params");
    let names: Vec<&str> = specs.iter().map(|s| s.name).collect();
    assert_eq!(
        names,
        [
            "speed_m_s",
            "force_threshold_n",
            "timeout_s",
            "stiffness_n_m",
            "rotational_stiffness_nm_rad",
            "damping_ratio"
        ]
    );
}

/// The documented task: the body is brought above the centred hole and pressed in; the task's
/// success depth is reached before the floor.
#[test]
fn the_documented_task_inserts_with_the_external_driver_and_primitive() {
    let out = run(&doc_task("doc", |t| t), &[]);
    assert_eq!(out.reason, EndReason::Success, "{}", out.end_text());
    // success.depth_m less the default z tolerance of 2 mm; the table top is at 0.
    assert!(out.depth_m >= 0.018 - 1e-9, "depth {} m", out.depth_m);
}

/// With the true hole 8 mm aside the press lands on the table top, succeeds on its force
/// threshold there, and the tree ends short of the goal.
#[test]
fn beside_the_hole_the_press_stops_on_the_table() {
    let out = run(&doc_task("aside", |t| t), &["driver.params.hole_offset_x_m=0.008"]);
    assert_eq!(out.reason, EndReason::TreeEndedShort, "{}", out.end_text());
    assert!(out.depth_m.abs() < 0.002, "depth {} m", out.depth_m);
}

/// A press that can never reach its threshold (200 N at 800 N/m takes 0.25 m past contact) fails
/// on its timeout.
#[test]
fn a_press_that_times_out_fails_the_tree() {
    let task = doc_task("timeout", |t| {
        t.replace("force_threshold_n: 5.0", "force_threshold_n: 200.0")
            .replace("timeout_s: 3.0", "timeout_s: 1.0")
    });
    let out = run(&task, &["driver.params.hole_offset_x_m=0.008"]);
    assert_eq!(out.reason, EndReason::TreeFailed, "{}", out.end_text());
}

/// The driver's own fault (its speed monitor) ends the trial as a built-in driver's does.
#[test]
fn a_driver_error_ends_the_trial_with_its_message() {
    let out = run(&doc_task("fault", |t| t), &["driver.params.max_speed_m_s=0.01"]);
    match &out.reason {
        EndReason::Error(e) => {
            // Classified without reading the text: the driver failed, its own error kept.
            assert_eq!(e.component, tacdiff_core::executor::Component::Driver, "{e:?}");
            assert!(e.cause().is_some(), "{e:?}");
            let m = out.reason.to_string();
            assert!(m.contains("driver fault") && m.contains("speed monitor"), "{m}");
        }
        other => panic!("expected a driver fault, got {other:?}"),
    }
}

#[test]
fn a_primitive_parameter_out_of_range_is_reported_at_its_line() {
    let task = doc_task("range", |t| t.replace("speed_m_s: 0.02", "speed_m_s: 5.0"));
    let mut reg = builtins();
    let err = load_task(&task, &[], &mut reg).err().expect("refused").to_string();
    assert!(err.contains("press-tree.yaml:15:") && err.contains("speed_m_s"), "{err}");
}

#[test]
fn a_driver_parameter_out_of_range_is_reported_at_its_line() {
    let mut reg = builtins();
    let task = doc_task("driver-range", |t| t);
    let text = std::fs::read_to_string(&task).expect("task").replace("mass_kg: 2.0", "mass_kg: -2.0");
    std::fs::write(&task, text).expect("write");
    let err = load_task(&task, &[], &mut reg).err().expect("refused").to_string();
    assert!(err.contains("press-task.yaml:13:") && err.contains("mass_kg"), "{err}");
}

fn hole() -> Pose {
    Pose::from_parts(
        tacdiff_core::nalgebra::Translation3::new(0.5, 0.0, 0.1),
        tacdiff_core::nalgebra::UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0),
    )
}

fn driver() -> Box<dyn RobotDriver> {
    let mut reg = Registry::new();
    reg.load(driver_lib()).expect("loads");
    let f = reg.driver("table_body").expect("registered");
    let ctx = DriverContext { object_file: None, hole: hole(), seed: 0 };
    f.create(&Params::defaults(f.params()), &ctx).expect("creates")
}

#[test]
fn a_panic_inside_the_driver_is_contained_and_reported() {
    let mut d = driver();
    d.start_trial(0).expect("starts");
    let err = d.write(&JointVector::from_element(f64::NAN)).expect_err("panics inside");
    assert!(err.to_string().contains("plugin panicked: table_body: non-finite torque"), "{err}");
    // The instance still works after the caught panic.
    let (mut s, mut m) = (RobotState::default(), RobotModel::default());
    d.read(&mut s, &mut m).expect("reads");
    assert!(d.write(&m.gravity).is_ok());
}

#[test]
fn the_driver_holds_its_weight_and_allocates_nothing_per_tick() {
    let mut d = driver();
    let setup = d.start_trial(3).expect("starts");
    assert!(setup.true_hole.is_some());
    let (mut s, mut m) = (RobotState::default(), RobotModel::default());
    d.read(&mut s, &mut m).expect("reads");
    let start = s.pose.translation.vector;
    // 50 mm above the hole entry, against the hole's z (which points down).
    assert!((start.z - 0.15).abs() < 1e-12, "{start:?}");
    let before = allocations();
    for _ in 0..2000 {
        d.read(&mut s, &mut m).expect("reads");
        let tau = m.gravity;
        d.write(&tau).expect("writes");
    }
    assert_eq!(allocations() - before, 0, "allocations in 2000 read/write ticks");
    // Gravity compensated exactly: it floats where it started, for 2 s.
    assert!((s.pose.translation.vector - start).norm() < 1e-9, "{:?}", s.pose.translation.vector);
    assert_eq!(m.mass[(0, 0)], 2.0);
    // Without compensation it falls: 9.81 m/s^2 for 0.1 s is about 49 mm (less the guides' drag).
    for _ in 0..100 {
        d.read(&mut s, &mut m).expect("reads");
        d.write(&JointVector::zeros()).expect("writes");
    }
    d.read(&mut s, &mut m).expect("reads");
    let fall = start.z - s.pose.translation.vector.z;
    assert!((fall - 0.049).abs() < 0.002, "fell {fall} m");
}

fn primitive_registry() -> Registry {
    let mut reg = Registry::new();
    reg.load(primitive_lib()).expect("loads");
    reg
}

/// Ticks `press` by hand: 1.0 s with no contact (still running), then a push-back over the
/// threshold (success); a second instance with no contact past its timeout fails.
#[test]
fn press_succeeds_on_its_threshold_fails_on_its_timeout_and_allocates_nothing() {
    let reg = primitive_registry();
    let f = reg.primitive("press").expect("registered");
    let mut params = Params::defaults(f.params());
    params.set("timeout_s", ParamValue::Scalar(1.5));
    let mut p = f.create(&params).expect("creates");
    let hole = hole();
    let mut state = RobotState {
        pose: hole * tacdiff_core::nalgebra::Translation3::new(0.0, 0.0, -0.01),
        ..Default::default()
    };
    let mut obs = Observation::default();
    let mut cmd = tacdiff_core::command::Command::hold(state.pose);
    let tick = |p: &mut Box<dyn tacdiff_core::primitive::Primitive>,
                t: f64,
                s: &RobotState,
                o: &Observation,
                c: &mut tacdiff_core::command::Command| {
        let ctx = TickContext { time_s: t, dt_s: 0.001, state: s, observation: o, hole: &hole, depth_m: 0.0 };
        p.tick(&ctx, c)
    };
    {
        let ctx = TickContext {
            time_s: 0.0,
            dt_s: 0.001,
            state: &state,
            observation: &obs,
            hole: &hole,
            depth_m: 0.0,
        };
        p.start(&ctx).expect("starts");
    }
    let before = allocations();
    for k in 0..1000 {
        assert_eq!(tick(&mut p, k as f64 * 1e-3, &state, &obs, &mut cmd).expect("ticks"), Status::Running);
    }
    assert_eq!(allocations() - before, 0, "allocations in 1000 ticks");
    // The set-point moved 0.01 m/s * 0.999 s down the hole axis (base -z).
    let moved = state.pose.translation.vector.z - cmd.pose.translation.vector.z;
    assert!((moved - 0.00999).abs() < 1e-9, "{moved}");
    assert!(
        (cmd.stiffness[(2, 2)] - 800.0).abs() < 1e-12
            && (cmd.damping[(2, 2)] - 2.0 * 800f64.sqrt()).abs() < 1e-9
    );
    obs.0[2] = -6.0;
    state.pose = hole;
    assert_eq!(tick(&mut p, 1.0, &state, &obs, &mut cmd).expect("ticks"), Status::Success);
    assert_eq!(cmd.pose.translation.vector, hole.translation.vector, "holds where it is");

    let mut q = f.create(&params).expect("creates");
    obs.0[2] = 0.0;
    {
        let ctx = TickContext {
            time_s: 0.0,
            dt_s: 0.001,
            state: &state,
            observation: &obs,
            hole: &hole,
            depth_m: 0.0,
        };
        q.start(&ctx).expect("starts");
    }
    assert_eq!(tick(&mut q, 1.4, &state, &obs, &mut cmd).expect("ticks"), Status::Running);
    assert_eq!(tick(&mut q, 1.6, &state, &obs, &mut cmd).expect("ticks"), Status::Failure);
}

#[test]
fn a_panic_inside_the_primitive_is_contained_and_reported() {
    let reg = primitive_registry();
    let f = reg.primitive("press").expect("registered");
    let mut p = f.create(&Params::defaults(f.params())).expect("creates");
    let hole = hole();
    let state = RobotState { pose: hole, ..Default::default() };
    let mut obs = Observation::default();
    obs.0[4] = f64::NAN;
    let mut cmd = tacdiff_core::command::Command::hold(hole);
    let ctx =
        TickContext { time_s: 0.0, dt_s: 0.001, state: &state, observation: &obs, hole: &hole, depth_m: 0.0 };
    p.start(&ctx).expect("starts");
    match p.tick(&ctx, &mut cmd) {
        Err(PluginError::Panicked(m)) => assert!(m.contains("press: non-finite observation"), "{m}"),
        other => panic!("expected a contained panic, got {other:?}"),
    }
}

#[test]
fn parameters_outside_the_declared_bounds_are_refused_before_the_plugin_sees_them() {
    let reg = primitive_registry();
    let f = reg.primitive("press").expect("registered");
    let mut params = Params::defaults(f.params());
    params.set("speed_m_s", ParamValue::Scalar(2.0));
    let err = f.create(&params).err().expect("refused");
    assert!(matches!(&err, PluginError::Params(m) if m.contains("speed_m_s")), "{err:?}");
    let mut params = Params::defaults(f.params());
    params.set("speed", ParamValue::Scalar(0.01));
    let err = f.create(&params).err().expect("refused");
    assert!(matches!(&err, PluginError::Params(m) if m.contains("unknown parameter `speed`")), "{err:?}");
}

#[test]
fn a_driver_built_for_another_api_version_is_refused() {
    let lib = library(&build(true), "tacdiff_example_driver");
    match load_library(&lib).err().expect("refused") {
        PluginError::VersionMismatch { found, expected, .. } => {
            assert_eq!(found, expected + 1)
        }
        other => panic!("expected a version mismatch, got {other:?}"),
    }
}

#[test]
fn the_cli_lists_both_kinds() {
    let out = Command::new(env!("CARGO_BIN_EXE_tacdiff"))
        .args(["plugins", "--json", "--load"])
        .arg(driver_lib())
        .arg("--load")
        .arg(primitive_lib())
        .env_remove("TACDIFF_PLUGIN_PATH")
        .output()
        .expect("runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let rows = v["plugins"].as_array().expect("rows");
    let kind = |name: &str| rows.iter().find(|r| r["name"] == name).map(|r| r["kind"].clone());
    assert_eq!(kind("table_body"), Some(serde_json::json!("driver")));
    assert_eq!(kind("press"), Some(serde_json::json!("primitive")));
}

/// The executor's tick with the external `press` as the tree's only leaf: the boundary crossing
/// inside the 1 kHz path allocates nothing.
#[test]
fn the_executor_ticks_the_external_primitive_without_allocating() {
    let task_path =
        doc_task("exec", |_| "root:\n  action: {primitive: press, params: {timeout_s: 100}}\n".into());
    let mut reg = builtins();
    let task = load_task(&task_path, &[], &mut reg).unwrap_or_else(|e| panic!("task loads: {e}"));
    let mut exec = task.build_executor(&reg, false).unwrap_or_else(|e| panic!("executor builds: {e}"));
    let mut state = RobotState::default();
    let mut model = RobotModel::default();
    for i in 0..6 {
        model.jacobian[(i, i)] = 1.0;
        model.body_jacobian[(i, i)] = 1.0;
    }
    state.pose = task.hole;
    exec.set_state(&state, &model);
    for k in 0..100 {
        exec.compute_tick(k as f64 * 1e-3).expect("tick");
    }
    let before = allocations();
    for k in 100..2100 {
        exec.compute_tick(k as f64 * 1e-3).expect("tick");
    }
    assert_eq!(allocations() - before, 0, "allocations in 2000 executor ticks");
    assert!(exec.tree().active_leaf().is_some(), "press is still running");
}

#[test]
fn the_guide_quotes_the_examples_exactly() {
    let guide = std::fs::read_to_string(root().join("doc/plugin-kinds.md")).expect("guide");
    for file in [
        "plugins/example-primitive/src/lib.rs",
        "plugins/example-primitive/Cargo.toml",
        "doc/examples/plugin-kinds/press-task.yaml",
        "doc/examples/plugin-kinds/press-tree.yaml",
    ] {
        let begin = format!("<!-- BEGIN {file} -->\n");
        let start = guide.find(&begin).unwrap_or_else(|| panic!("guide does not quote {file}")) + begin.len();
        let block = &guide[start..];
        let block = &block[block.find('\n').map_or(0, |i| i + 1)..];
        let end = block.find("```\n<!-- END -->").expect("end marker");
        let actual = std::fs::read_to_string(root().join(file)).expect("source");
        assert_eq!(&block[..end], actual, "doc/plugin-kinds.md is out of date for {file}");
    }
}
