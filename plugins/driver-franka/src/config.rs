//! The driver's task-file parameters and what they resolve to.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};
use tacdiff_core::params::{Choice, Param, ParamSpec, Params};

/// The FER/Panda ready pose [rad] (also a valid FR3 pose).
pub const READY_Q: [f64; 7] = [0.0, -FRAC_PI_4, 0.0, -3.0 * FRAC_PI_4, 0.0, FRAC_PI_2, FRAC_PI_4];

/// libfranka's example lower collision thresholds (contact is flagged above them) [Nm].
const TORQUE_LOWER: [f64; 7] = [20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0];
/// Upper collision thresholds (the robot's own reflex stops above them) [Nm]: twice the
/// example's lower ones, so that the framework's reflexes (doc/safety.md) act first and the
/// robot's stay a backstop.
const TORQUE_UPPER: [f64; 7] = [40.0, 40.0, 36.0, 36.0, 32.0, 28.0, 24.0];
/// Lower Cartesian collision thresholds [N x3, Nm x3].
const FORCE_LOWER: [f64; 6] = [20.0, 20.0, 20.0, 20.0, 20.0, 20.0];
/// Upper Cartesian collision thresholds [N x3, Nm x3]: above the 82 N sustained contact the
/// shipped expert skills need in simulation (doc/safety.md) and below the framework's 150 N
/// reflex would leave no margin, so the robot's reflex sits just under it.
const FORCE_UPPER: [f64; 6] = [120.0, 120.0, 120.0, 30.0, 30.0, 30.0];

const ADDRESS: Param<str> = Param::text(
    "address",
    Some(""),
    "The robot's FCI address: host or host:port (port 1337 when absent); required",
);
const REALTIME: Param<Realtime> = Param::choice(
    "realtime",
    "enforce",
    "enforce: the control thread must get SCHED_FIFO on a real-time kernel (libfranka's default); ignore: skip the checks (simulators)",
);
const RT_PRIORITY: Param<i64> = Param::integer(
    "rt_priority",
    0.0 as i64,
    0.0,
    99.0,
    "SCHED_FIFO priority of the control thread (0: the highest, as libfranka sets it with realtime: enforce)",
);
const CPU: Param<i64> =
    Param::integer("cpu", -1, -1.0, 1023.0, "Pin the control thread to this CPU (-1: no pinning)");
const LIMIT_RATE: Param<bool> = Param::flag(
    "limit_rate",
    true,
    "Limit the torque rate to the robot's 1000 Nm/s before sending (libfranka's limit_rate)",
);
const TORQUE_RATE: Param<f64> = Param::scalar(
    "torque_rate_nm_s",
    "Nm/s",
    1000.0,
    10.0,
    1000.0,
    "Torque-rate limit of the commands (the robot's own is 1000 Nm/s; lower leaves margin for a loaded simulator)",
);
const CUTOFF: Param<f64> = Param::scalar(
    "cutoff_hz",
    "Hz",
    100.0,
    1.0,
    1000.0,
    "First-order low-pass cut-off on the commanded torques (1000: off; libfranka's default is 100)",
);
const COLLISION_TORQUE_LOWER: Param<[f64; 7]> = Param::vector(
    "collision_torque_lower_nm",
    "Nm",
    &TORQUE_LOWER,
    0.0,
    200.0,
    "Joint torques above which the robot flags contact",
);
const COLLISION_TORQUE_UPPER: Param<[f64; 7]> = Param::vector(
    "collision_torque_upper_nm",
    "Nm",
    &TORQUE_UPPER,
    0.0,
    200.0,
    "Joint torques above which the robot's own reflex stops the motion",
);
const COLLISION_FORCE_LOWER: Param<[f64; 6]> = Param::vector(
    "collision_force_lower",
    "N, Nm",
    &FORCE_LOWER,
    0.0,
    300.0,
    "Cartesian forces [N x3] and torques [Nm x3] above which the robot flags contact",
);
const COLLISION_FORCE_UPPER: Param<[f64; 6]> = Param::vector(
    "collision_force_upper",
    "N, Nm",
    &FORCE_UPPER,
    0.0,
    300.0,
    "Cartesian forces [N x3] and torques [Nm x3] above which the robot's own reflex stops the motion",
);
const EE_XYZ: Param<[f64; 3]> = Param::vector(
    "ee_xyz_m",
    "m",
    &[0.0, 0.0, 0.0],
    -1.0,
    1.0,
    "End-effector frame (the TCP) relative to the nominal end effector set in Desk (NE_T_EE translation)",
);
const EE_RPY: Param<[f64; 3]> = Param::vector(
    "ee_rpy_rad",
    "rad",
    &[0.0, 0.0, 0.0],
    -std::f64::consts::PI,
    std::f64::consts::PI,
    "End-effector frame rotation relative to the nominal end effector (roll, pitch, yaw about fixed x, y, z)",
);
const LOAD_MASS: Param<f64> =
    Param::scalar("load_mass_kg", "kg", 0.0, 0.0, 3.0, "Payload mass (0: no payload is set)");
const LOAD_COM: Param<[f64; 3]> = Param::vector(
    "load_com_m",
    "m",
    &[0.0, 0.0, 0.0],
    -1.0,
    1.0,
    "Payload centre of mass in the flange frame",
);
const LOAD_INERTIA: Param<[f64; 3]> = Param::vector(
    "load_inertia_kg_m2",
    "kg m^2",
    &[0.0, 0.0, 0.0],
    0.0,
    1.0,
    "Payload principal inertia about its centre of mass (diagonal, flange axes)",
);
const MOVE_TO_START: Param<bool> = Param::flag(
    "move_to_start",
    false,
    "Before each trial, move in joint space to start_q (a real robot cannot re-seed its hole: this is how trials start alike)",
);
const START_Q: Param<[f64; 7]> = Param::vector(
    "start_q",
    "rad",
    &READY_Q,
    -3.1,
    3.8,
    "Joint configuration each trial starts from when move_to_start is on",
);
const START_SPEED: Param<f64> =
    Param::scalar("start_speed_rad_s", "rad/s", 0.3, 0.01, 1.0, "Peak joint speed of the move to start_q");
const EXTERNAL_WRENCH: Param<WrenchSource> = Param::choice(
    "external_wrench",
    "robot",
    "robot: the robot's estimate K_F_ext_hat_K; observer: this driver's momentum observer on the model and the commanded torques (for servers that publish none, such as franka-sim)",
);
const OBSERVER_GAIN: Param<f64> = Param::scalar(
    "observer_gain",
    "1/s",
    50.0,
    1.0,
    500.0,
    "The observer's gain K_O: its estimate follows the external torque with time constant 1 / K_O",
);
const NULLSPACE_DAMPING: Param<f64> = Param::scalar(
    "nullspace_damping_nms_rad",
    "Nms/rad",
    0.0,
    0.0,
    10.0,
    "Joint damping in the null space of the TCP Jacobian, added to the executor's torques: the self-motion of the 7-joint arm is otherwise undamped under a Cartesian law (a robot's joint friction damps it; franka-sim starts each torque motion with one)",
);
const COMMAND_DELAY_TICKS: Param<i64> = Param::integer(
    "command_delay_ticks",
    1,
    0.0,
    5.0,
    "Control ticks between a state and the tick the robot applies the command answering it (1 on an FCI); the executor caps the Cartesian damping at what a loop with this delay can carry",
);
const MODEL: Param<ModelSource> = Param::choice(
    "model",
    "robot",
    "Dynamic model: robot (the URDF the robot serves; an FER's built-in model on FCI v5) or fer (franka-rs's built-in FER/Panda model)",
);

/// The driver's parameters (task file: `driver: {plugin: franka, params: {...}}`).
pub const PARAMS: &[ParamSpec] = &[
    ADDRESS.spec(),
    REALTIME.spec(),
    RT_PRIORITY.spec(),
    CPU.spec(),
    LIMIT_RATE.spec(),
    TORQUE_RATE.spec(),
    CUTOFF.spec(),
    COLLISION_TORQUE_LOWER.spec(),
    COLLISION_TORQUE_UPPER.spec(),
    COLLISION_FORCE_LOWER.spec(),
    COLLISION_FORCE_UPPER.spec(),
    EE_XYZ.spec(),
    EE_RPY.spec(),
    LOAD_MASS.spec(),
    LOAD_COM.spec(),
    LOAD_INERTIA.spec(),
    MOVE_TO_START.spec(),
    START_Q.spec(),
    START_SPEED.spec(),
    EXTERNAL_WRENCH.spec(),
    OBSERVER_GAIN.spec(),
    NULLSPACE_DAMPING.spec(),
    COMMAND_DELAY_TICKS.spec(),
    MODEL.spec(),
];

/// Whether real-time scheduling is required.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Realtime {
    /// The control thread must run SCHED_FIFO on a real-time kernel.
    Enforce,
    /// Skip the checks.
    Ignore,
}

impl Choice for Realtime {
    const NAMES: &'static [&'static str] = &["enforce", "ignore"];
    fn from_index(index: usize) -> Option<Self> {
        [Self::Enforce, Self::Ignore].get(index).copied()
    }
}

/// Where the external wrench comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WrenchSource {
    /// The robot's estimate K_F_ext_hat_K.
    Robot,
    /// This driver's momentum observer.
    Observer,
}

impl Choice for WrenchSource {
    const NAMES: &'static [&'static str] = &["robot", "observer"];
    fn from_index(index: usize) -> Option<Self> {
        [Self::Robot, Self::Observer].get(index).copied()
    }
}

/// Where the dynamic model comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelSource {
    /// What the robot serves.
    Robot,
    /// franka-rs's built-in FER model.
    Fer,
}

impl Choice for ModelSource {
    const NAMES: &'static [&'static str] = &["robot", "fer"];
    fn from_index(index: usize) -> Option<Self> {
        [Self::Robot, Self::Fer].get(index).copied()
    }
}

/// The resolved settings.
#[derive(Clone, Debug, PartialEq)]
pub struct FrankaConfig {
    /// host or host:port.
    pub address: String,
    /// Real-time requirement.
    pub realtime: Realtime,
    /// SCHED_FIFO priority (0: highest).
    pub rt_priority: i32,
    /// CPU to pin the control thread to.
    pub cpu: Option<usize>,
    /// Torque-rate limiting on.
    pub limit_rate: bool,
    /// Torque-rate limit [Nm/s].
    pub torque_rate_nm_s: f64,
    /// Low-pass cut-off [Hz].
    pub cutoff_hz: f64,
    /// Collision thresholds: joint lower/upper [Nm], Cartesian lower/upper [N, Nm].
    pub torque_lower: [f64; 7],
    /// See `torque_lower`.
    pub torque_upper: [f64; 7],
    /// See `torque_lower`.
    pub force_lower: [f64; 6],
    /// See `torque_lower`.
    pub force_upper: [f64; 6],
    /// NE_T_EE translation [m].
    pub ee_xyz_m: [f64; 3],
    /// NE_T_EE rotation (roll, pitch, yaw) [rad].
    pub ee_rpy_rad: [f64; 3],
    /// Payload mass [kg].
    pub load_mass_kg: f64,
    /// Payload centre of mass [m].
    pub load_com_m: [f64; 3],
    /// Payload inertia diagonal [kg m^2].
    pub load_inertia: [f64; 3],
    /// Move to `start_q` before each trial.
    pub move_to_start: bool,
    /// Start configuration [rad].
    pub start_q: [f64; 7],
    /// Peak joint speed of the start move [rad/s].
    pub start_speed_rad_s: f64,
    /// Model source.
    pub model: ModelSource,
    /// The momentum observer's gain [1/s] when it replaces the robot's wrench estimate.
    pub observer_gain: Option<f64>,
    /// Ticks between a state and the tick its command acts.
    pub command_delay_ticks: u32,
    /// Null-space joint damping [Nms/rad].
    pub nullspace_damping: f64,
}

impl FrankaConfig {
    /// Reads and checks the settings; the error names the parameter.
    pub fn from_params(params: &Params) -> Result<Self, String> {
        let mut p = params.clone();
        p.fill_defaults(PARAMS);
        let address = p.get(ADDRESS).trim().to_string();
        if address.is_empty() {
            return Err("address: the franka driver needs the robot's address (host or host:port), e.g. --set driver.params.address=172.16.0.2".into());
        }
        if let Some((host, port)) = address.rsplit_once(':')
            && (host.is_empty() || port.parse::<u16>().map_or(true, |p| p == 0))
        {
            return Err(format!("address: `{address}` is not host or host:port with a port in 1..65535"));
        }
        let realtime = p.get(REALTIME);
        let model = p.get(MODEL);
        let observer_gain = match p.get(EXTERNAL_WRENCH) {
            WrenchSource::Robot => None,
            WrenchSource::Observer => Some(p.get(OBSERVER_GAIN)),
        };
        // `p` is a copy, so a value of the wrong type (one that skipped the load check) is
        // reported here, by name, rather than by the framework.
        if let Some(name) = p.take_undeclared_reads().into_iter().next() {
            let expected =
                PARAMS.iter().find(|s| s.name == name).map_or("declared".into(), |s| s.type_name());
            return Err(format!("{name}: expected {expected}"));
        }
        let cpu = p.get(CPU);
        let config = Self {
            address,
            realtime,
            rt_priority: p.get(RT_PRIORITY) as i32,
            cpu: usize::try_from(cpu).ok(),
            limit_rate: p.get(LIMIT_RATE),
            torque_rate_nm_s: p.get(TORQUE_RATE),
            cutoff_hz: p.get(CUTOFF),
            torque_lower: p.get(COLLISION_TORQUE_LOWER),
            torque_upper: p.get(COLLISION_TORQUE_UPPER),
            force_lower: p.get(COLLISION_FORCE_LOWER),
            force_upper: p.get(COLLISION_FORCE_UPPER),
            ee_xyz_m: p.get(EE_XYZ),
            ee_rpy_rad: p.get(EE_RPY),
            load_mass_kg: p.get(LOAD_MASS),
            load_com_m: p.get(LOAD_COM),
            load_inertia: p.get(LOAD_INERTIA),
            move_to_start: p.get(MOVE_TO_START),
            start_q: p.get(START_Q),
            start_speed_rad_s: p.get(START_SPEED),
            model,
            observer_gain,
            command_delay_ticks: p.get(COMMAND_DELAY_TICKS).clamp(0, 5) as u32,
            nullspace_damping: p.get(NULLSPACE_DAMPING),
        };
        for i in 0..7 {
            if config.torque_lower[i] > config.torque_upper[i] {
                return Err(format!(
                    "collision_torque_lower_nm[{i}] = {} is above collision_torque_upper_nm[{i}] = {}",
                    config.torque_lower[i], config.torque_upper[i]
                ));
            }
        }
        for i in 0..6 {
            if config.force_lower[i] > config.force_upper[i] {
                return Err(format!(
                    "collision_force_lower[{i}] = {} is above collision_force_upper[{i}] = {}",
                    config.force_lower[i], config.force_upper[i]
                ));
            }
        }
        Ok(config)
    }

    /// NE_T_EE as the column-major 4x4 the FCI takes.
    pub fn ne_t_ee(&self) -> [f64; 16] {
        let [r, p, y] = self.ee_rpy_rad;
        let rot = nalgebra::Rotation3::from_euler_angles(r, p, y);
        let m = rot.matrix();
        let t = self.ee_xyz_m;
        let mut out = [0.0; 16];
        for c in 0..3 {
            for row in 0..3 {
                out[c * 4 + row] = m[(row, c)];
            }
        }
        out[12] = t[0];
        out[13] = t[1];
        out[14] = t[2];
        out[15] = 1.0;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tacdiff_core::params::ParamValue;

    fn with(name: &str, v: ParamValue) -> Params {
        let mut p = Params::defaults(PARAMS);
        p.set("address", ParamValue::Text("127.0.0.1:1337".into()));
        p.set(name, v);
        p
    }

    #[test]
    fn address_is_required_and_checked() {
        let e = FrankaConfig::from_params(&Params::defaults(PARAMS)).expect_err("no address");
        assert!(e.starts_with("address:"), "{e}");
        let e = FrankaConfig::from_params(&with("address", ParamValue::Text("host:99999".into())))
            .expect_err("bad port");
        assert!(e.contains("host:99999"), "{e}");
        let c =
            FrankaConfig::from_params(&with("address", ParamValue::Text("172.16.0.2".into()))).expect("ok");
        assert_eq!(c.address, "172.16.0.2");
    }

    #[test]
    fn bad_choices_name_the_parameter() {
        let e = FrankaConfig::from_params(&with("realtime", ParamValue::Text("sometimes".into())))
            .expect_err("bad realtime");
        assert!(e.starts_with("realtime:"), "{e}");
        let e =
            FrankaConfig::from_params(&with("model", ParamValue::Text("ur5".into()))).expect_err("bad model");
        assert!(e.starts_with("model:"), "{e}");
        let e = FrankaConfig::from_params(&with("collision_force_lower", ParamValue::Vector(vec![200.0; 6])))
            .expect_err("lower above upper");
        assert!(e.contains("collision_force_lower[0]"), "{e}");
    }

    #[test]
    fn ee_frame_is_column_major() {
        let mut c = FrankaConfig::from_params(&with("cpu", ParamValue::Integer(-1))).expect("ok");
        assert_eq!(c.cpu, None);
        c.ee_xyz_m = [0.1, 0.2, 0.3];
        c.ee_rpy_rad = [0.0, 0.0, std::f64::consts::FRAC_PI_2];
        let m = c.ne_t_ee();
        // Rz(90 deg): the x axis (first column) becomes +y.
        assert!((m[0]).abs() < 1e-12 && (m[1] - 1.0).abs() < 1e-12);
        assert_eq!(&m[12..16], &[0.1, 0.2, 0.3, 1.0]);
    }
}

#[cfg(test)]
mod kinematics {
    use super::*;

    /// franka-rs's FER model puts the flange where the Panda's published modified-DH table
    /// (the chain the project's MuJoCo scene is built from) does: (0.30689, 0, 0.59028) at the
    /// ready pose, z pointing down; and with the cuboid scene's NE_T_EE (the hand's -pi/4 and
    /// the peg tip 0.1484 m out) the TCP at the start configuration of `tacdiff sim export
    /// --seed 100000` is the scene's start pose, (0.5, 0, 0.12): the DH chain evaluated by hand.
    #[test]
    fn the_fer_model_matches_the_dh_chain_of_the_scene() {
        let m = franka::Model::native_fer();
        let mut id = [0.0; 16];
        for i in 0..4 {
            id[i * 5] = 1.0;
        }
        let p = m.pose_q(franka::Frame::Flange, &READY_Q, &id, &id);
        let expected = [0.306_891, 0.0, 0.590_282];
        for i in 0..3 {
            assert!((p[12 + i] - expected[i]).abs() < 1e-5, "flange at {:?}", &p[12..15]);
        }
        assert!((p[10] + 1.0).abs() < 1e-6, "flange z points down: {}", p[10]);
        let mut c = FrankaConfig::from_params(&{
            let mut p = Params::defaults(PARAMS);
            p.set("address", tacdiff_core::params::ParamValue::Text("127.0.0.1".into()));
            p
        })
        .expect("config");
        c.ee_xyz_m = [0.0, 0.0, 0.1484];
        c.ee_rpy_rad = [0.0, 0.0, -FRAC_PI_4];
        let start = [0.0, 0.117_973_327, 0.0, -2.393_671_197, 0.0, 2.511_644_524, FRAC_PI_4];
        let tcp = m.pose_q(franka::Frame::EndEffector, &start, &c.ne_t_ee(), &id);
        let expected = [0.5, 0.0, 0.12];
        for i in 0..3 {
            assert!((tcp[12 + i] - expected[i]).abs() < 1e-5, "TCP at {:?}", &tcp[12..15]);
        }
    }
}
