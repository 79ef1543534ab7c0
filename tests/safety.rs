//! The safety layer end to end on the MuJoCo Panda: each injected fault and each bad command ends
//! the trial the defined way, with a reason named from what the executor observed; the commanded
//! wrench stays within its limits on every tick; the trace keeps every tick up to the end.
//!
//! Run with `--nocapture` to print the fault matrix (fault, ending, max commanded wrench, max TCP
//! speed, max contact force).

use serde_json::Value;
use std::path::PathBuf;
use tacdiff_core::safety::{DEFAULT_FEED_FORWARD, DEFAULT_WRENCH};

mod common;
use common::{root, tacdiff};

fn scratch(name: &str) -> PathBuf {
    common::scratch("safety", name)
}

/// One trial's result and its trace.
struct Trial {
    result: Value,
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Trial {
    fn kind(&self) -> &str {
        self.result["reason"]["kind"].as_str().unwrap_or("")
    }
    fn detail(&self) -> &Value {
        &self.result["reason"]["detail"]
    }
    fn text(&self) -> &str {
        self.result["reason"]["text"].as_str().unwrap_or("")
    }
    fn col(&self, name: &str) -> Vec<f64> {
        let i = self.header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"));
        self.rows.iter().map(|r| r[i].parse::<f64>().unwrap_or(f64::NAN)).collect()
    }
    /// The largest |commanded wrench| per axis over the trace, as sent.
    fn max_command(&self) -> [f64; 6] {
        let mut m = [0.0f64; 6];
        for (i, a) in ["cmd_fx", "cmd_fy", "cmd_fz", "cmd_tx", "cmd_ty", "cmd_tz"].iter().enumerate() {
            for v in self.col(a) {
                assert!(v.is_finite(), "non-finite {a} sent");
                m[i] = m[i].max(v.abs());
            }
        }
        m
    }
    fn ticks(&self) -> u64 {
        (self.result["time_s"].as_f64().unwrap_or(0.0) * 1000.0).round() as u64
    }
    fn row(&self, label: &str) -> String {
        let c = self.max_command();
        let p = &self.result["peaks"];
        format!(
            "| {label} | {} | {:.1} N / {:.2} Nm | {:.3} m/s | {:.1} N ({:.1} N sustained 5 ms) |",
            self.text(),
            c[..3].iter().fold(0.0f64, |a, b| a.max(*b)),
            c[3..].iter().fold(0.0f64, |a, b| a.max(*b)),
            p["tcp_speed_m_s"].as_f64().unwrap_or(f64::NAN),
            p["contact_force_n"].as_f64().unwrap_or(f64::NAN),
            p["sustained_contact_force_n"].as_f64().unwrap_or(f64::NAN),
        )
    }
}

/// Runs one trial of `task` (seed 0) with `sets`, traced, and reads its result and trace.
fn trial(name: &str, task: &str, sets: &[&str]) -> Trial {
    let dir = scratch(&format!("{name}-run"));
    let trace_dir = dir.join("traces");
    let trace = trace_dir.to_string_lossy().into_owned();
    let mut args = vec!["run", task, "--trials", "1", "--seed", "0", "--json", "--trace", &trace];
    for s in sets {
        args.push("--set");
        args.push(s);
    }
    let out = tacdiff(&args);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{name}: {stderr}");
    let v: Value =
        serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{name}: {e}\n{stdout}\n{stderr}"));
    let result = v["results"][0].clone();
    let csv = std::fs::read_to_string(trace_dir.join("trace-seed-0.csv")).expect("trace written");
    let mut lines = csv.lines();
    let header = lines.next().unwrap_or_default().split(',').map(str::to_string).collect();
    let rows = lines.map(|l| l.split(',').map(str::to_string).collect()).collect();
    let t = Trial { result, header, rows };
    // Every tick up to the end is in the trace, and nothing sent broke the default limits.
    assert!(t.rows.len() as u64 >= t.ticks(), "{name}: {} rows for {} ticks", t.rows.len(), t.ticks());
    let c = t.max_command();
    for i in 0..6 {
        assert!(
            c[i] <= DEFAULT_WRENCH[i] + 1e-9,
            "{name}: commanded {} on axis {i} beyond {}",
            c[i],
            DEFAULT_WRENCH[i]
        );
    }
    eprintln!("{}", t.row(name));
    t
}

fn assert_stop(t: &Trial, limit: &str, source: &str) {
    assert_eq!(t.kind(), "safety_stop", "{}", t.text());
    assert_eq!(t.detail()["limit"], limit, "{}", t.text());
    assert_eq!(t.detail()["source"], source, "{}", t.text());
    // The defined stop: its ticks are in the trace, the feed-forward ramps to zero.
    let phases: Vec<String> = {
        let i = t.header.iter().position(|h| h == "phase").expect("phase column");
        t.rows.iter().map(|r| r[i].clone()).collect()
    };
    let stop_rows = phases.iter().filter(|p| *p == "stop").count();
    assert!(stop_rows >= 50, "{stop_rows} stop ticks");
    for a in ["ff_fx", "ff_fy", "ff_fz", "ff_tx", "ff_ty", "ff_tz"] {
        let last = *t.col(a).last().expect("rows");
        assert!(last.abs() < 1.0, "{a} = {last} at the end of the stop");
    }
}

const POLICY_TASK: &str = "trees/tasks/cuboid-policy-expert.yaml";
const EXPERT_TASK: &str = "trees/tasks/cuboid-expert.yaml";

#[test]
fn a_nan_policy_stops_on_its_non_finite_output() {
    let t = trial("policy-nan", POLICY_TASK, &["faults=[{kind: policy_nan, at_s: 2.5}]"]);
    assert_stop(&t, "non_finite", "policy");
    assert!(t.ticks() >= 2500, "ran {} ticks before the fault", t.ticks());
}

#[test]
fn a_nan_filter_stops_on_its_non_finite_output() {
    // Before the safety layer this trial held the last torque open-loop and reported success.
    let t = trial("filter-nan", POLICY_TASK, &["faults=[{kind: filter_nan, at_s: 2.5}]"]);
    assert_stop(&t, "non_finite", "filter");
}

#[test]
fn a_stalled_policy_ends_as_a_fault_instead_of_hanging() {
    let started = std::time::Instant::now();
    let t = trial(
        "policy-stall",
        POLICY_TASK,
        &["faults=[{kind: policy_stall, at_s: 2.5}]", "safety.inference_deadline_s=0.5"],
    );
    assert_eq!(t.kind(), "fault", "{}", t.text());
    assert_eq!(t.detail()["fault"], "policy_stalled");
    assert!(started.elapsed().as_secs() < 120, "took {:?}", started.elapsed());
}

#[test]
fn a_slow_policy_changes_nothing_in_virtual_time_at_a_configured_rate() {
    let normal = trial("policy-normal", POLICY_TASK, &[]);
    let slow = trial("policy-slow", POLICY_TASK, &["faults=[{kind: policy_slow, factor: 10}]"]);
    assert_eq!(normal.result["success"], slow.result["success"]);
    assert_eq!(normal.result["time_s"], slow.result["time_s"], "virtual time simulates the rate");
    assert_eq!(normal.col("cmd_fz"), slow.col("cmd_fz"));
}

#[test]
fn a_force_spike_trips_the_contact_reflex() {
    let t = trial(
        "ft-spike",
        EXPERT_TASK,
        &["faults=[{kind: ft_spike, at_s: 1.0, duration_s: 0.005, wrench: [0, 0, 300, 0, 0, 0]}]"],
    );
    assert_stop(&t, "contact_force", "measured");
    // Sustained for the reflex window (5 ms), not a single sample.
    let at = t.detail()["time_s"].as_f64().unwrap_or(0.0);
    assert!((1.003..1.0065).contains(&at), "tripped at {at} s");
}

#[test]
fn an_unphysical_force_is_a_fault_not_a_result() {
    let t = trial(
        "ft-unphysical",
        EXPERT_TASK,
        &["faults=[{kind: ft_spike, at_s: 1.0, wrench: [0, 0, 8000, 0, 0, 0]}]"],
    );
    assert_eq!(t.kind(), "fault", "{}", t.text());
    assert_eq!(t.detail()["fault"], "unphysical");
}

#[test]
fn a_driver_error_mid_task_ends_the_trial_with_the_driver_s_reason() {
    let t = trial("driver-error", EXPERT_TASK, &["faults=[{kind: driver_error, at_s: 1.2}]"]);
    assert_eq!(t.kind(), "error", "{}", t.text());
    assert!(t.text().contains("communication with the robot lost"), "{}", t.text());
    assert_eq!(t.ticks(), 1200);
}

#[test]
fn a_robot_reflex_ends_the_trial_as_a_fault_naming_the_robot_s_reason() {
    let t = trial("robot-reflex", EXPERT_TASK, &["faults=[{kind: robot_reflex, at_s: 1.2}]"]);
    assert_eq!(t.kind(), "fault", "{}", t.text());
    assert_eq!(t.detail()["fault"], "robot", "{}", t.text());
    assert!(
        t.text().contains("robot stopped the motion") && t.text().contains("cartesian_reflex"),
        "{}",
        t.text()
    );
    assert_eq!(t.ticks(), 1200);
}

#[test]
fn a_feed_forward_beyond_its_limit_stops_whoever_produced_it() {
    // The policy's push (10 N) against a tightened z limit: the filter's output trips it.
    let t = trial("ff-limit", POLICY_TASK, &["safety.feed_forward=[60, 60, 5, 15, 15, 15]"]);
    assert_stop(&t, "feed_forward", "filter");
    assert_eq!(t.detail()["axis"], 2);
    let ff = t.col("ff_fz");
    assert!(ff.iter().all(|v| v.abs() <= 5.0 + 1e-9), "F_ff beyond the limit was sent");
}

fn script_task(name: &str, script: &str) -> PathBuf {
    let dir = scratch(name);
    let r = root().display();
    std::fs::write(dir.join("prim.rhai"), script).expect("script");
    std::fs::write(
        dir.join("tree.yaml"),
        format!(
            "root:\n  sequence:\n    - subtree: {r}/trees/approach-contact.yaml\n    - script: {{file: prim.rhai}}\n"
        ),
    )
    .expect("tree");
    let task = dir.join("task.yaml");
    std::fs::write(
        &task,
        format!(
            "driver: {{plugin: mujoco}}\nobject: {r}/trees/objects/cuboid.yaml\nhole: {{position_m: [0.5, 0.0, 0.1]}}\ntree: tree.yaml\nsuccess: {{depth_m: 0.02}}\ntime_limit_s: 6\n"
        ),
    )
    .expect("task");
    task
}

#[test]
fn a_script_commanding_an_absurd_wrench_is_stopped_at_once() {
    let task = script_task("script-wrench", "fn tick(p) { #{wrench: [0.0, 0.0, 1e308, 0.0, 0.0, 0.0]} }\n");
    let t = trial("script-wrench", &task.to_string_lossy(), &[]);
    assert_stop(&t, "feed_forward", "primitive");
    assert!(t.max_command()[2] <= DEFAULT_FEED_FORWARD[2] + 1e-9);
}

#[test]
fn a_script_commanding_an_absurd_stiffness_is_stopped() {
    let task = script_task(
        "script-stiffness",
        "fn tick(p) { #{stiffness: [1e300, 500.0, 500.0, 50.0, 50.0, 50.0]} }\n",
    );
    let t = trial("script-stiffness", &task.to_string_lossy(), &[]);
    assert_stop(&t, "stiffness", "primitive");
}

#[test]
fn a_script_commanding_a_far_set_point_is_stopped_by_the_wrench_limit() {
    let task = script_task("script-offset", "fn tick(p) { #{offset: [1e6, 0.0, 0.0]} }\n");
    let t = trial("script-offset", &task.to_string_lossy(), &[]);
    assert_stop(&t, "wrench", "control_law");
    let p = t.result["peaks"]["tcp_speed_m_s"].as_f64().unwrap_or(f64::NAN);
    assert!(p < 0.5, "TCP reached {p} m/s");
}

#[test]
fn a_script_that_throws_ends_the_trial_through_the_stop() {
    let task =
        script_task("script-throws", "fn tick(p) { if p.elapsed > 0.2 { throw \"sensor gone\"; } #{} }\n");
    let t = trial("script-throws", &task.to_string_lossy(), &[]);
    assert_eq!(t.kind(), "error", "{}", t.text());
    assert!(t.text().contains("sensor gone"), "{}", t.text());
    let phases = t.header.iter().position(|h| h == "phase").expect("phase column");
    assert!(t.rows.iter().filter(|r| r[phases] == "stop").count() >= 50);
}

#[test]
fn a_success_condition_that_fails_at_run_time_is_a_fault_not_false() {
    let t =
        trial("condition", EXPERT_TASK, &["success.condition=f_ext((depth() * 0.0).to_int() + 9) < 1000.0"]);
    assert_eq!(t.kind(), "fault", "{}", t.text());
    assert_eq!(t.detail()["fault"], "condition");
}

#[test]
fn shipped_expert_tasks_trip_no_default_limit() {
    // (cuboid-policy-expert does not insert in this scene; it must still run without a trip.)
    for (task, min_successes) in [(EXPERT_TASK, 3), (POLICY_TASK, 0)] {
        let out = tacdiff(&["run", task, "--trials", "4", "--jobs", "2", "--json"]);
        let v: Value = serde_json::from_slice(&out.stdout).expect("json");
        assert_eq!(v["safety_stops"], 0, "{task}: {}", v["results"]);
        assert!(v["successes"].as_u64().unwrap_or(0) >= min_successes, "{task}: {}", v["results"]);
    }
}
