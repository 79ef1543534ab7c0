//! Tree semantics, with a probe primitive that logs its lifecycle.

use crate::command::Command;
use crate::observation::Observation;
use crate::params::{ExprContext, Param, ParamSpec, Params};
use crate::plugin::{PluginError, PluginSource, Registry};
use crate::primitive::{Primitive, PrimitiveFactory, Status, TickContext};
use crate::robot::RobotState;
use crate::script::{ScriptEngine, ScriptLimits, SignalValues, Signals};
use crate::spatial::Pose;
use crate::tree::{TreeRuntime, load_tree};
use std::sync::{Arc, Mutex};

type Log = Arc<Mutex<Vec<String>>>;

struct Probe {
    name: String,
    ticks: i64,
    succeed: bool,
    count: i64,
    log: Log,
}

impl Primitive for Probe {
    fn start(&mut self, _: &TickContext<'_>) -> Result<(), PluginError> {
        self.count = 0;
        self.log.lock().map_err(|_| PluginError::failed("log"))?.push(format!("{} start", self.name));
        Ok(())
    }
    fn tick(&mut self, _: &TickContext<'_>, _: &mut Command) -> Result<Status, PluginError> {
        self.count += 1;
        self.log.lock().map_err(|_| PluginError::failed("log"))?.push(format!("{} tick", self.name));
        Ok(if self.ticks >= 0 && self.count >= self.ticks {
            if self.succeed { Status::Success } else { Status::Failure }
        } else {
            Status::Running
        })
    }
    fn halt(&mut self) {
        if let Ok(mut l) = self.log.lock() {
            l.push(format!("{} halt", self.name));
        }
    }
}

const NAME: Param<str> = Param::text("name", Some("p"), "label in the log");
const TICKS: Param<i64> = Param::integer("ticks", -1, -1.0, 1e6, "ticks until done (-1: never)");
const SUCCEED: Param<bool> = Param::flag("succeed", true, "succeed (else fail) when done");

const PROBE_PARAMS: &[ParamSpec] = &[NAME.spec(), TICKS.spec(), SUCCEED.spec()];

struct ProbeFactory(Log);

impl PrimitiveFactory for ProbeFactory {
    fn name(&self) -> &str {
        "probe"
    }
    fn description(&self) -> &str {
        "test probe"
    }
    fn params(&self) -> &[ParamSpec] {
        PROBE_PARAMS
    }
    fn create(&self, p: &Params) -> Result<Box<dyn Primitive>, PluginError> {
        Ok(Box::new(Probe {
            name: p.get(NAME).to_string(),
            ticks: p.get(TICKS),
            succeed: p.get(SUCCEED),
            count: 0,
            log: self.0.clone(),
        }))
    }
}

struct Harness {
    tree: TreeRuntime,
    log: Log,
    signals: Arc<Signals>,
    cycle: u64,
}

fn harness(yaml: &str) -> Harness {
    let log: Log = Arc::default();
    let mut registry = Registry::new();
    registry.add_primitive(Arc::new(ProbeFactory(log.clone())), PluginSource::BuiltIn);
    let dir = std::env::temp_dir().join(format!(
        "tacdiff-tree-test-{}-{}",
        std::process::id(),
        rand::random::<u64>()
    ));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("tree.yaml");
    std::fs::write(&path, yaml).expect("write tree");
    let signals = Arc::new(Signals::default());
    let engine = ScriptEngine::new(signals.clone(), ScriptLimits::default());
    let def = load_tree(&path, &registry, &ExprContext { engine: &engine, vars: None }).expect("tree loads");
    let tree = TreeRuntime::build(def, &registry, &engine).expect("tree builds");
    Harness { tree, log, signals, cycle: 0 }
}

impl Harness {
    /// One 1 ms cycle; returns the root status and whether a primitive wrote the command.
    fn tick(&mut self) -> (Status, bool) {
        let t = self.cycle as f64 * 1e-3;
        self.cycle += 1;
        self.signals.publish(&SignalValues { time_s: t, ..Default::default() });
        let state = RobotState::default();
        let obs = Observation::default();
        let hole = Pose::identity();
        let ctx = TickContext {
            time_s: t,
            dt_s: 1e-3,
            state: &state,
            observation: &obs,
            hole: &hole,
            depth_m: 0.0,
        };
        let mut cmd = Command::hold(Pose::identity());
        let r = self.tree.tick(&ctx, &mut cmd).expect("tick");
        (r.status, r.wrote_command)
    }

    fn run_until_done(&mut self, max: usize) -> (Status, usize) {
        for k in 1..=max {
            let (s, _) = self.tick();
            if s != Status::Running {
                return (s, k);
            }
        }
        (Status::Running, max)
    }

    fn log(&self) -> Vec<String> {
        self.log.lock().map(|l| l.clone()).unwrap_or_default()
    }
}

fn probe(name: &str, ticks: i64, succeed: bool) -> String {
    format!("{{action: {{primitive: probe, params: {{name: {name}, ticks: {ticks}, succeed: {succeed}}}}}}}")
}

#[test]
fn sequence_runs_children_in_order_and_moves_on_within_the_cycle() {
    let mut h = harness(&format!(
        "root:\n  sequence:\n    - {}\n    - {}\n",
        probe("a", 2, true),
        probe("b", 1, true)
    ));
    assert_eq!(h.run_until_done(10), (Status::Success, 2));
    assert_eq!(h.log(), ["a start", "a tick", "a tick", "b start", "b tick"]);
}

#[test]
fn sequence_fails_at_the_first_failure() {
    let mut h = harness(&format!(
        "root:\n  sequence:\n    - {}\n    - {}\n",
        probe("a", 1, false),
        probe("b", 1, true)
    ));
    assert_eq!(h.run_until_done(10), (Status::Failure, 1));
    assert!(!h.log().iter().any(|l| l.starts_with('b')));
}

#[test]
fn fallback_tries_the_next_child_after_a_failure() {
    let mut h = harness(&format!(
        "root:\n  fallback:\n    - {}\n    - {}\n",
        probe("a", 2, false),
        probe("b", 3, true)
    ));
    assert_eq!(h.run_until_done(10), (Status::Success, 4));
    assert_eq!(h.log(), ["a start", "a tick", "a tick", "b start", "b tick", "b tick", "b tick"]);
}

#[test]
fn timeout_fires_inside_a_reactive_sequence() {
    // bonsai's own Timeout restarts every tick inside a memoryless sequence and never fires.
    let yaml = format!(
        "root:\n  reactive_sequence:\n    - condition: \"time() >= 0.0\"\n    - timeout:\n        seconds: 0.005\n        child: {}\n",
        probe("a", -1, true)
    );
    let mut h = harness(&yaml);
    let (status, cycles) = h.run_until_done(100);
    assert_eq!((status, cycles), (Status::Failure, 6));
    let log = h.log();
    assert_eq!(log.iter().filter(|l| *l == "a start").count(), 1, "{log:?}");
    assert_eq!(log.iter().filter(|l| *l == "a tick").count(), 5);
    assert_eq!(log.last().map(String::as_str), Some("a halt"));
}

#[test]
fn wait_completes_inside_a_reactive_sequence() {
    let yaml = "root:\n  reactive_sequence:\n    - condition: \"true\"\n    - wait: {seconds: 0.01}\n";
    let mut h = harness(yaml);
    assert_eq!(h.run_until_done(100), (Status::Success, 11));
}

#[test]
fn an_abandoned_action_is_halted_and_the_executor_holds() {
    // The condition stops holding at t = 3 ms: the running action must get its halt.
    let yaml = format!(
        "root:\n  reactive_fallback:\n    - condition: \"time() >= 0.003\"\n    - {}\n",
        probe("a", -1, true)
    );
    let mut h = harness(&yaml);
    assert_eq!(h.tick(), (Status::Running, true));
    assert_eq!(h.tick(), (Status::Running, true));
    assert_eq!(h.tick(), (Status::Running, true));
    assert_eq!(h.tick(), (Status::Success, false));
    assert_eq!(h.log(), ["a start", "a tick", "a tick", "a tick", "a halt"]);
}

#[test]
fn reactive_sequence_halts_the_running_child_when_a_condition_fails() {
    let yaml = format!(
        "root:\n  reactive_sequence:\n    - condition: \"time() < 0.002\"\n    - {}\n",
        probe("a", -1, true)
    );
    let mut h = harness(&yaml);
    assert_eq!(h.run_until_done(10), (Status::Failure, 3));
    assert_eq!(h.log(), ["a start", "a tick", "a tick", "a halt"]);
}

#[test]
fn retry_restarts_a_failing_child_until_the_attempts_run_out() {
    let yaml = format!("root:\n  retry:\n    attempts: 3\n    child: {}\n", probe("a", 2, false));
    let mut h = harness(&yaml);
    assert_eq!(h.run_until_done(100), (Status::Failure, 6));
    let log = h.log();
    assert_eq!(log.iter().filter(|l| *l == "a start").count(), 3, "{log:?}");
}

#[test]
fn retry_stops_at_the_first_success() {
    let yaml = format!(
        "root:\n  retry:\n    attempts: 5\n    child:\n      sequence:\n        - {}\n        - condition: \"time() >= 0.004\"\n",
        probe("a", 1, true)
    );
    let mut h = harness(&yaml);
    // Attempt k runs at cycle k (time k-1 ms); the condition first holds at t = 4 ms, attempt 5.
    assert_eq!(h.run_until_done(100), (Status::Success, 5));
    assert_eq!(h.log().iter().filter(|l| *l == "a start").count(), 5);
}

#[test]
fn parallel_any_halts_the_losers() {
    let yaml = format!(
        "root:\n  parallel:\n    policy: any\n    children:\n      - {}\n      - {}\n",
        probe("a", 2, true),
        probe("b", -1, true)
    );
    let mut h = harness(&yaml);
    assert_eq!(h.run_until_done(10), (Status::Success, 2));
    assert_eq!(h.log().last().map(String::as_str), Some("b halt"));
}

#[test]
fn invert_and_always_succeed() {
    let mut h = harness(&format!("root:\n  invert: {}\n", probe("a", 1, true)));
    assert_eq!(h.run_until_done(10), (Status::Failure, 1));
    let mut h = harness(&format!("root:\n  always_succeed: {}\n", probe("a", 1, false)));
    assert_eq!(h.run_until_done(10), (Status::Success, 1));
}

#[test]
fn reset_starts_over() {
    let mut h = harness(&format!("root:\n  sequence:\n    - {}\n", probe("a", 1, true)));
    assert_eq!(h.run_until_done(10), (Status::Success, 1));
    h.tree.reset();
    h.cycle = 0;
    assert_eq!(h.run_until_done(10), (Status::Success, 1));
    assert_eq!(h.log(), ["a start", "a tick", "a start", "a tick"]);
}

/// Writes `files` (name, text) into a fresh folder and loads the first.
fn load_files(files: &[(String, String)]) -> Result<crate::tree::TreeDef, crate::diag::Diagnostics> {
    let log: Log = Arc::default();
    let mut registry = Registry::new();
    registry.add_primitive(Arc::new(ProbeFactory(log)), PluginSource::BuiltIn);
    let dir = std::env::temp_dir().join(format!(
        "tacdiff-tree-limits-{}-{}",
        std::process::id(),
        rand::random::<u64>()
    ));
    std::fs::create_dir_all(&dir).expect("temp dir");
    for (name, text) in files {
        std::fs::write(dir.join(name), text).expect("write tree");
    }
    let engine = ScriptEngine::new(Arc::new(Signals::default()), ScriptLimits::default());
    let r = load_tree(&dir.join(&files[0].0), &registry, &ExprContext { engine: &engine, vars: None });
    let _ = std::fs::remove_dir_all(&dir);
    r
}

/// A chain of `n` files, each including the next (`twice`: two times) and the last an action.
fn chain(n: usize, twice: bool) -> Vec<(String, String)> {
    (0..n)
        .map(|i| {
            let text = if i + 1 == n {
                "root:\n  action: {primitive: probe}\n".to_string()
            } else if twice {
                format!(
                    "root:\n  sequence:\n    - subtree: t{}.yaml\n    - subtree: t{}.yaml\n",
                    i + 1,
                    i + 1
                )
            } else {
                format!("root:\n  sequence:\n    - subtree: t{}.yaml\n", i + 1)
            };
            (format!("t{i}.yaml"), text)
        })
        .collect()
}

#[test]
fn subtrees_nest_at_most_32_files_deep() {
    // The root file and 32 levels of subtrees load.
    let def = load_files(&chain(33, false)).expect("33 files load");
    assert_eq!(def.files.len(), 33);
    // A chain of 1000 files (which overflowed the stack) stops at level 33 with an error.
    let e = load_files(&chain(1000, false)).err().map(|d| d.to_string()).unwrap_or_default();
    assert!(e.contains("t32.yaml:3:7: subtree"), "{e}");
    assert!(e.contains("t33.yaml: subtrees nest more than 32 files deep"), "{e}");
    assert_eq!(e.lines().count(), 1, "{e}");
}

#[test]
fn an_exponential_tree_stops_at_10000_nodes() {
    // 2^30 leaves if expanded: refused once 10,000 nodes were read, quickly and in little memory.
    let started = std::time::Instant::now();
    let e = load_files(&chain(31, true)).err().map(|d| d.to_string()).unwrap_or_default();
    assert!(e.contains("the tree has more than 10000 nodes with its subtrees inlined"), "{e}");
    assert_eq!(e.lines().count(), 1, "{e}");
    assert!(started.elapsed().as_secs() < 60);
    // 12 files: 2047 sequences and 2048 actions, 4095 nodes: fine.
    assert!(load_files(&chain(12, true)).is_ok());
}

#[test]
fn nodes_nest_at_most_256_deep() {
    // 30 files of 10 nested inverts each, the last ending in an action: 301 levels.
    let files: Vec<(String, String)> = (0..30)
        .map(|i| {
            let inner = if i == 29 {
                "action: {primitive: probe}".to_string()
            } else {
                format!("subtree: t{}.yaml", i + 1)
            };
            let mut text = String::from("root:\n");
            let mut indent = String::from("  ");
            for _ in 0..10 {
                text.push_str(&format!("{indent}invert:\n"));
                indent.push_str("  ");
            }
            text.push_str(&format!("{indent}{inner}\n"));
            (format!("t{i}.yaml"), text)
        })
        .collect();
    let e = load_files(&files).err().map(|d| d.to_string()).unwrap_or_default();
    assert!(e.contains("the tree nests more than 256 nodes deep"), "{e}");
    assert!(load_files(&files[20..]).is_ok());
}

#[test]
fn status_changes_report_each_change_once_and_a_halt_as_idle() {
    // The condition holds for t < 2.5 ms (cycles 1-3) and fails in cycle 4, which halts `a`.
    let yaml = format!(
        "root:\n  reactive_sequence:\n    - condition: \"time() < 0.0025\"\n    - {}\n",
        probe("a", -1, true)
    );
    let mut h = harness(&yaml);
    let mut seen = Vec::new();
    for _ in 0..6 {
        let (s, _) = h.tick();
        let def = h.tree.def();
        for c in h.tree.status_changes() {
            let n = &def.nodes[c.node as usize];
            seen.push(format!("{} {} {:?}", h.cycle, n.path, c.status));
        }
        if s != Status::Running {
            break;
        }
    }
    assert_eq!(
        seen,
        [
            "1 root.reactive_sequence[0] Some(Success)",
            "1 root.reactive_sequence[1] Some(Running)",
            "1 root Some(Running)",
            "4 root.reactive_sequence[0] Some(Failure)",
            "4 root.reactive_sequence[1] None",
            "4 root Some(Failure)",
        ]
    );
    // A finished tree ticks no node: nothing changes.
    h.tick();
    assert!(h.tree.status_changes().is_empty());
    assert_eq!(h.tree.status_changes_dropped(), 0);
}
