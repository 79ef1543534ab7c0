//! Rhai limits and error positions.

use super::*;
use crate::command::{Command, FeedForward};
use crate::observation::Observation;
use crate::primitive::{Primitive, ScriptPrimitive, ScriptPrimitiveSpec, Status, TickContext};
use crate::robot::RobotState;
use crate::spatial::Pose;

fn engine() -> ScriptEngine {
    ScriptEngine::new(Arc::new(Signals::default()), ScriptLimits::default())
}

fn origin() -> ScriptOrigin {
    ScriptOrigin { file: "tree.yaml".into(), line: 7, col: 20 }
}

fn script_file(body: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "tacdiff-script-test-{}-{}",
        std::process::id(),
        rand::random::<u64>()
    ));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let p = dir.join("prim.rhai");
    std::fs::write(&p, body).expect("write script");
    p
}

fn tick_script(p: &mut ScriptPrimitive) -> Result<(Status, Command), crate::error::PluginError> {
    let state = RobotState::default();
    let obs = Observation::default();
    let hole = Pose::identity();
    let ctx =
        TickContext { time_s: 0.0, dt_s: 1e-3, state: &state, observation: &obs, hole: &hole, depth_m: 0.0 };
    let mut cmd = Command::hold(Pose::identity());
    p.start(&ctx)?;
    let s = p.tick(&ctx, &mut cmd)?;
    Ok((s, cmd))
}

#[test]
fn conditions_are_expressions_and_cannot_loop() {
    // No statements, so no loops: a condition cannot run away.
    assert!(Condition::compile(&engine(), "{ let x = 0; loop { x += 1; } x > 0 }", origin()).is_err());
}

#[test]
fn an_oversized_condition_stops_with_its_position() {
    let mut c =
        Condition::compile(&engine(), "\"a\".pad(100000, \"b\") == \"\"", origin()).expect("compiles");
    let e = c.check().expect_err("must hit the string limit");
    assert_eq!(e.file, PathBuf::from("tree.yaml"));
    assert_eq!(e.line, 7);
    assert!(e.message.to_lowercase().contains("length of string"), "{}", e.message);
}

#[test]
fn a_condition_must_be_a_bool() {
    let mut c = Condition::compile(&engine(), "1 + 2", origin()).expect("compiles");
    let e = c.check().expect_err("not a bool");
    assert!(e.message.contains("not a bool"), "{}", e.message);
}

#[test]
fn a_syntax_error_is_reported_at_compile_time() {
    let e = Condition::compile(&engine(), "depth( > 2", origin()).err().expect("syntax error");
    assert_eq!(e.line, 7);
    assert!(e.col >= 20);
}

#[test]
fn signals_reach_conditions() {
    let signals = Arc::new(Signals::default());
    let eng = ScriptEngine::new(signals.clone(), ScriptLimits::default());
    let mut c = Condition::compile(&eng, "depth() > 0.028 && f_ext(2) < -1.0", origin()).expect("compiles");
    let mut obs = [0.0; 18];
    obs[2] = -3.0;
    signals.publish(&SignalValues {
        time_s: 1.0,
        depth_m: 0.03,
        observation: Some(&obs),
        hole_position: [0.0; 3],
    });
    assert_eq!(c.check(), Ok(true));
    signals.publish(&SignalValues {
        time_s: 1.0,
        depth_m: 0.02,
        observation: Some(&obs),
        hole_position: [0.0; 3],
    });
    assert_eq!(c.check(), Ok(false));
}

#[test]
fn out_of_range_signal_index_is_an_error() {
    // A constant index is refused when compiling; a computed one when it is evaluated.
    assert!(Condition::compile(&engine(), "f_ext(9) > 0.0", origin()).is_err());
    let mut c =
        Condition::compile(&engine(), "f_ext(time().to_int() + 9) > 0.0", origin()).expect("compiles");
    let e = c.check().expect_err("index 9 at run time");
    assert!(e.message.contains("index 9 out of range 0..5"), "{}", e.message);
}

#[test]
fn a_runaway_script_primitive_names_file_and_line() {
    let f =
        script_file("// a bad primitive\nfn tick(p) {\n    let n = 0; while true { n += 1; }\n    #{}\n}\n");
    let mut p = ScriptPrimitive::load(&engine(), ScriptPrimitiveSpec { file: &f, params: rhai::Map::new() })
        .expect("loads");
    let e = tick_script(&mut p).expect_err("runaway").to_string();
    // The operation limit is reported at the function that ran away.
    assert!(e.contains(&format!("{}:2:", f.display())), "{e}");
    assert!(e.to_lowercase().contains("too many operations"), "{e}");
}

#[test]
fn deep_recursion_hits_the_call_limit() {
    let f = script_file("fn down(n) { down(n + 1) }\nfn tick(p) { down(0) }\n");
    let mut p = ScriptPrimitive::load(&engine(), ScriptPrimitiveSpec { file: &f, params: rhai::Map::new() })
        .expect("loads");
    let e = tick_script(&mut p).expect_err("too deep").to_string();
    assert!(
        e.to_lowercase().contains("stack overflow")
            || e.to_lowercase().contains("too deep")
            || e.contains("call"),
        "{e}"
    );
}

#[test]
fn huge_strings_and_arrays_are_refused() {
    let f = script_file("fn tick(p) { let s = \"x\"; for i in 0..20 { s += s; } #{} }\n");
    let mut p = ScriptPrimitive::load(&engine(), ScriptPrimitiveSpec { file: &f, params: rhai::Map::new() })
        .expect("loads");
    let e = tick_script(&mut p).expect_err("string too long").to_string();
    assert!(e.to_lowercase().contains("length of string"), "{e}");
    let f = script_file("fn tick(p) { let a = []; for i in 0..5000 { a.push(i); } #{} }\n");
    let mut p = ScriptPrimitive::load(&engine(), ScriptPrimitiveSpec { file: &f, params: rhai::Map::new() })
        .expect("loads");
    let e = tick_script(&mut p).expect_err("array too large").to_string();
    assert!(e.to_lowercase().contains("size of array"), "{e}");
}

#[test]
fn a_throwing_script_reports_its_line() {
    let f = script_file("fn tick(p) {\n  if p.elapsed >= 0.0 {\n    throw \"stuck\";\n  }\n  #{}\n}\n");
    let mut p = ScriptPrimitive::load(&engine(), ScriptPrimitiveSpec { file: &f, params: rhai::Map::new() })
        .expect("loads");
    let e = tick_script(&mut p).expect_err("throws").to_string();
    assert!(e.contains(":3:") && e.contains("stuck"), "{e}");
}

#[test]
fn a_script_without_tick_is_refused() {
    let f = script_file("fn start(p) { }\n");
    let e = ScriptPrimitive::load(&engine(), ScriptPrimitiveSpec { file: &f, params: rhai::Map::new() })
        .err()
        .expect("no tick");
    assert!(e.message.contains("fn tick"), "{}", e.message);
}

#[test]
fn a_script_primitive_commands_a_wrench_and_finishes() {
    let f =
        script_file("fn tick(p) { #{ wrench: [0.0, 0.0, p.push, 0.0, 0.0, 0.0], status: \"success\" } }\n");
    let mut params = rhai::Map::new();
    params.insert("push".into(), rhai::Dynamic::from_float(7.5));
    let mut p = ScriptPrimitive::load(&engine(), ScriptPrimitiveSpec { file: &f, params }).expect("loads");
    let (s, cmd) = tick_script(&mut p).expect("ticks");
    assert_eq!(s, Status::Success);
    assert_eq!(cmd.feed_forward, FeedForward::Wrench(nalgebra::Vector6::new(0.0, 0.0, 7.5, 0.0, 0.0, 0.0)));
}

#[test]
fn a_script_returning_a_bad_command_is_refused() {
    let f = script_file("fn tick(p) { #{ wrench: [1.0, 2.0] } }\n");
    let mut p = ScriptPrimitive::load(&engine(), ScriptPrimitiveSpec { file: &f, params: rhai::Map::new() })
        .expect("loads");
    assert!(tick_script(&mut p).is_err());
}

#[test]
fn signal_calls_become_variables() {
    let (text, used) =
        super::signals::rewrite_calls("depth() > 0.028 && f_ext(2) < -1.0 || \"time()\" == x(1)");
    assert_eq!(text, "depth > 0.028 && f_ext_2 < -1.0 || \"time()\" == x(1)");
    let names: Vec<&str> = used.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["depth", "f_ext_2"]);
}

#[test]
fn unknown_functions_and_constant_indices_are_refused_at_compile_time() {
    let e = |src: &str| Condition::compile(&engine(), src, origin()).err().map(|e| e.to_string());
    // Rhai itself would only notice these when evaluating them, and `false && ...` never does.
    let m = e("depth() < 0.0 && frobnicate(1) > 0.0").unwrap_or_default();
    assert!(m.contains("unknown function `frobnicate` with 1 argument;"), "{m}");
    assert!(m.starts_with("tree.yaml:7:37:"), "{m}");
    let m = e("depth() > 0.0 || f_ext(9) > 1.0").unwrap_or_default();
    assert!(m.contains("f_ext(9): index 9 out of range 0..5"), "{m}");
    let m = e("hole_pos(3) > 0.0").unwrap_or_default();
    assert!(m.contains("hole_pos(3): index 3 out of range 0..2"), "{m}");
    let m = e("depth(1) > 0.0").unwrap_or_default();
    assert!(m.contains("unknown function `depth` with 1 argument"), "{m}");
    let m = e("f_ext() > 0.0").unwrap_or_default();
    assert!(m.contains("unknown function `f_ext` with 0 arguments"), "{m}");
    let m = e("depth() > limit").unwrap_or_default();
    assert!(m.contains("unknown variable `limit`"), "{m}");
    let m = e("f_ext(0).frob() > 0.0").unwrap_or_default();
    assert!(m.contains("unknown method `frob` with 1 argument"), "{m}");
    // What works: signals with constant and computed indices, bare signal names, the standard
    // library as functions and methods, keywords.
    for ok in [
        "depth() > 0.028 && f_ext(2) < -5.0",
        "f_ext(1 + 1) < 0.0",
        "depth > 0.0 && force < 10.0",
        "abs(f_ext(0)) + f_in(5).abs() < max(1.0, twist(3)) && lateral() < 0.001",
        "sqrt(hole_pos(0) * hole_pos(0)) >= 0.0 && time() < 10.0",
        "type_of(depth()) == \"f64\"",
        "\"a\".pad(3, \"b\") == \"abb\"",
    ] {
        assert_eq!(e(ok), None, "{ok}");
    }
}
