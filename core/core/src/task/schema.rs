//! The task and tree schema as data, for the generated reference. A test checks that every key
//! listed here is one serde accepts and that none is missing, so the reference cannot drift.

/// One documented key: path, type, default, meaning.
pub type SchemaRow = (&'static str, &'static str, &'static str, &'static str);

/// Task file keys.
pub const TASK_SCHEMA: &[SchemaRow] = &[
    ("name", "string", "-", "a name for logs"),
    ("description", "string", "-", "what the task does"),
    ("driver.plugin", "string", "required", "robot driver (`tacdiff plugins`): `mujoco`, `point_mass`, ..."),
    ("driver.params", "mapping", "{}", "driver parameters (see Drivers below)"),
    ("object", "path", "-", "object file (peg and hole geometry) for simulators, relative to the task file"),
    ("hole.position_m", "[x, y, z] m", "required", "nominal hole entry centre in the robot base frame"),
    (
        "hole.rpy_rad",
        "[r, p, y] rad",
        "[pi, 0, 0]",
        "nominal hole frame orientation (z into the hole); default: a hole in a table",
    ),
    ("tree", "path", "required", "tree file, relative to the task file"),
    ("policy.backend", "string", "-", "policy backend for `policy_insert` (`tacdiff plugins`)"),
    ("policy.params", "mapping", "{}", "backend parameters; paths are relative to the task file"),
    (
        "policy.rate_hz",
        "number > 0",
        "measured",
        "inference rate in virtual time; absent: the measured inference time",
    ),
    (
        "filter.plugin",
        "string",
        "ds",
        "feed-forward filter: `ds` (the paper's) or `hold` (no-filter ablation)",
    ),
    ("filter.params", "mapping", "{}", "filter parameters"),
    ("success.depth_m", "number m", "required", "the TCP must reach this depth along the hole axis"),
    (
        "success.tolerance",
        "6 numbers m, rad",
        "[0.01, 0.01, 0.002, 0.05, 0.05, 0.05]",
        "per-axis pose tolerance against the goal (x, y, z, rotation vector)",
    ),
    ("success.condition", "Rhai bool expression", "-", "an extra condition that must also hold"),
    ("time_limit_s", "number > 0 s", "15", "time limit per trial"),
    ("seed", "integer", "0", "base seed; trial k uses seed + k"),
    ("trials", "integer", "1", "default number of trials for `tacdiff run`"),
    ("record.trace", "bool", "false", "keep a per-tick trace of every trial"),
    ("record.out", "path", "-", "folder for trace CSVs"),
    ("vars", "mapping name -> number", "{}", "constants for `= expr` parameters"),
    ("plugins", "list of paths", "[]", "external plugin libraries to load"),
    (
        "safety.feed_forward",
        "6 numbers N, Nm",
        "[60, 60, 60, 15, 15, 15]",
        "|F_ff| limit per axis (TCP frame), after the filter; beyond it the task stops",
    ),
    (
        "safety.wrench",
        "6 numbers N, Nm",
        "[60, 60, 60, 45, 45, 45]",
        "|F_cmd| limit per axis: the whole commanded wrench (F_ff + spring + damper), clamped and stopping",
    ),
    (
        "safety.stiffness",
        "6 numbers N/m, Nm/rad",
        "[5000 x3, 1000 x3]",
        "largest stiffness a command may ask for (negative is refused too)",
    ),
    (
        "safety.damping",
        "6 numbers Ns/m, Nms/rad",
        "[1000 x3, 100 x3]",
        "largest damping a command may ask for",
    ),
    ("safety.tcp_speed_m_s", "number m/s", "0.5", "measured TCP speed limit"),
    ("safety.tcp_angular_speed_rad_s", "number rad/s", "2.0", "measured TCP angular speed limit"),
    (
        "safety.workspace_m",
        "number m",
        "0.3",
        "half-size of the box around the nominal hole the TCP must stay in",
    ),
    (
        "safety.contact_force_n",
        "number N",
        "150",
        "contact reflex: measured external force that stops the task",
    ),
    (
        "safety.contact_torque_nm",
        "number Nm",
        "20",
        "contact reflex: measured external torque that stops the task",
    ),
    (
        "safety.contact_reflex_s",
        "number s",
        "0.005",
        "the reflex acts on force and torque sustained this long (a one-step impact impulse does not trip it)",
    ),
    (
        "safety.stop_ramp_s",
        "number s",
        "0.05",
        "a stop ramps the feed-forward to zero over this time, holding the pose",
    ),
    (
        "safety.hold_stiffness",
        "6 numbers N/m, Nm/rad",
        "[1000 x3, 60 x3]",
        "stiffness of the hold during a stop",
    ),
    (
        "safety.inference_deadline_s",
        "number s",
        "10",
        "virtual time: wall-clock deadline of one policy call; past it the trial ends as a fault",
    ),
    (
        "safety.action_age_s",
        "number s",
        "0.2",
        "real time: the policy's latest action may be at most this old",
    ),
    (
        "safety.overruns_in_a_row",
        "integer",
        "10",
        "real time: this many 1 ms overruns in a row stop the task",
    ),
    (
        "faults",
        "list of {kind, at_s, duration_s, wrench, factor}",
        "[]",
        "fault injection for testing: policy_nan, policy_stall, policy_slow, ft_spike, driver_error, robot_reflex, filter_nan",
    ),
];

/// Tree node types.
pub const TREE_NODES: &[SchemaRow] = &[
    (
        "sequence",
        "list of nodes",
        "-",
        "children in order; fails at the first failure; resumes at the running child",
    ),
    ("fallback (select)", "list of nodes", "-", "children in order until one succeeds"),
    (
        "reactive_sequence",
        "list of nodes",
        "-",
        "re-checks earlier children every tick; halts the running child when one fails",
    ),
    (
        "reactive_fallback",
        "list of nodes",
        "-",
        "re-tries earlier children every tick; halts a later running child when one succeeds",
    ),
    ("parallel", "{policy: all|any, children: [...]}", "-", "ticks all children every cycle"),
    (
        "timeout",
        "{seconds, child}",
        "-",
        "fails and halts its child after `seconds` [s]; works inside reactive composites",
    ),
    ("retry", "{attempts, child}", "-", "restarts a failing child, `attempts` tries in all"),
    ("invert", "node", "-", "swaps success and failure"),
    ("always_succeed", "node", "-", "turns failure into success"),
    ("wait", "{seconds}", "-", "succeeds after `seconds` [s]; the executor holds meanwhile"),
    ("condition", "Rhai expression", "-", "success when true, failure when false"),
    ("action", "{primitive, params, name}", "-", "a primitive (see Primitives below)"),
    (
        "script",
        "{file, params, name}",
        "-",
        "a primitive written in Rhai (`fn tick(p)` returns a command map)",
    ),
    ("subtree", "path", "-", "another tree file, inlined"),
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::task::TaskSpec;
    use std::collections::BTreeSet;

    fn keys(v: &serde_yaml::Value, prefix: &str, out: &mut BTreeSet<String>) {
        if let serde_yaml::Value::Mapping(m) = v {
            for (k, v) in m {
                let k = k.as_str().unwrap_or_default();
                let path = if prefix.is_empty() { k.to_string() } else { format!("{prefix}.{k}") };
                let leaf_maps = ["driver.params", "policy.params", "filter.params", "vars"];
                if matches!(v, serde_yaml::Value::Mapping(_)) && !leaf_maps.contains(&path.as_str()) {
                    keys(v, &path, out);
                } else {
                    out.insert(path);
                }
            }
        }
    }

    #[test]
    fn task_schema_lists_exactly_the_fields_serde_knows() {
        let text = "driver: {plugin: x}\nhole: {position_m: [0, 0, 0]}\ntree: t.yaml\nsuccess: {depth_m: 0.01, condition: 'true'}\n\
                    policy: {backend: b, rate_hz: 1.0}\nobject: o.yaml\nrecord: {out: o}\nname: n\ndescription: d\n\
                    safety: {tcp_speed_m_s: 0.4}\nfaults: [{kind: filter_nan}]\n";
        let spec: TaskSpec = serde_yaml::from_str(text).expect("sample task parses");
        let value = serde_yaml::to_value(&spec).expect("serialises");
        let mut found = BTreeSet::new();
        keys(&value, "", &mut found);
        let listed: BTreeSet<String> = TASK_SCHEMA.iter().map(|r| r.0.to_string()).collect();
        assert_eq!(found, listed);
    }
}
