//! The simulated, torque-controlled Panda: [`MujocoDriver`] implements the core's
//! [`RobotDriver`].

use crate::object::ObjectSpec;
use crate::panda;
use crate::scene::{self, SUBSTEPS};
use mujoco_rs::mujoco_c::{mj_jac, mj_jacBodyCom, mjtWarning};
use mujoco_rs::prelude::{MjData, MjModel, MjtObjBase};
use nalgebra::{
    Isometry3, Matrix3, Matrix6, Point3, Quaternion, SMatrix, Translation3, UnitQuaternion, Vector3, Vector6,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use tacdiff_core::driver::{DriverError, DriverInfo, RobotDriver, TrialSetup};
use tacdiff_core::params::{Param, ParamSpec, Params};
use tacdiff_core::robot::{RobotModel, RobotState};
use tacdiff_core::spatial::{JOINTS, Jacobian, JointMatrix, JointVector, Pose, Wrench, pose_error};

/// Control period [s].
pub const PERIOD_S: f64 = 0.001;

/// The object YAML when the task names none.
pub(crate) const OBJECT_FILE: Param<str> = Param::text(
    "object_file",
    Some(""),
    "Object YAML (trees/objects/*.yaml); used when the task names no object",
);
const HOLE_OFFSET_XY: Param<f64> = Param::scalar(
    "hole_offset_xy_m",
    "m",
    0.002,
    0.0,
    0.05,
    "Per-trial hole perturbation: uniform in +-this along the hole's x and y",
);
const HOLE_YAW: Param<f64> = Param::scalar(
    "hole_yaw_rad",
    "rad",
    PI / 90.0,
    0.0,
    0.785,
    "Per-trial hole perturbation: uniform rotation in +-this about the hole axis",
);
const START_HEIGHT: Param<f64> = Param::scalar(
    "start_height_m",
    "m",
    0.02,
    0.0,
    0.3,
    "Start pose: TCP this far above the nominal hole entry, pointing into it",
);
const START_OFFSET_XY: Param<f64> = Param::scalar(
    "start_offset_xy_m",
    "m",
    0.0,
    0.0,
    0.05,
    "Start pose: seeded uniform offset in +-this along the hole's x and y",
);
const START_YAW: Param<f64> = Param::scalar(
    "start_yaw_rad",
    "rad",
    0.0,
    0.0,
    0.785,
    "Start pose: seeded uniform rotation in +-this about the hole axis",
);
const FT_NOISE_FORCE: Param<f64> = Param::scalar(
    "ft_noise_force_n",
    "N",
    0.0,
    0.0,
    100.0,
    "F/T sensor: Gaussian noise std on each force component",
);
const FT_NOISE_TORQUE: Param<f64> = Param::scalar(
    "ft_noise_torque_nm",
    "Nm",
    0.0,
    0.0,
    10.0,
    "F/T sensor: Gaussian noise std on each torque component",
);
const FT_DRIFT_FORCE: Param<f64> = Param::scalar(
    "ft_drift_force_n_per_sqrt_s",
    "N/sqrt(s)",
    0.0,
    0.0,
    100.0,
    "F/T sensor: bias random walk on each force component (std after 1 s); starts at 0 each trial",
);
const FT_DRIFT_TORQUE: Param<f64> = Param::scalar(
    "ft_drift_torque_nm_per_sqrt_s",
    "Nm/sqrt(s)",
    0.0,
    0.0,
    10.0,
    "F/T sensor: bias random walk on each torque component (std after 1 s); starts at 0 each trial",
);
const FT_LOWPASS: Param<f64> = Param::scalar(
    "ft_lowpass_hz",
    "Hz",
    0.0,
    0.0,
    500.0,
    "F/T sensor: first-order low-pass cut-off on the contact wrench (0: off, the raw per-tick mean)",
);
const PEG_CHAMFER: Param<f64> = Param::scalar(
    "peg_chamfer_m",
    "m",
    0.0,
    0.0,
    0.01,
    "Edge break: 45-degree chamfer leg on the peg's tip edges (0: the object file's peg_chamfer_m, sharp by default)",
);
const HOLE_CHAMFER: Param<f64> = Param::scalar(
    "hole_chamfer_m",
    "m",
    0.0,
    0.0,
    0.01,
    "Edge break: 45-degree chamfer leg on the hole's entry edge (0: the object file's hole_chamfer_m, sharp by default)",
);
const JOINT_COULOMB_FRICTION: Param<f64> = Param::scalar(
    "joint_coulomb_friction",
    "1",
    0.0,
    0.0,
    2.0,
    "Scale on the Panda's Coulomb joint friction identified by Gaz et al. 2019 (0.15-0.36 Nm), as MuJoCo frictionloss (0: none, 1: as identified)",
);

/// The driver's parameters (task file: `driver: {plugin: mujoco, ...}`).
pub const PARAMS: &[ParamSpec] = &[
    OBJECT_FILE.spec(),
    HOLE_OFFSET_XY.spec(),
    HOLE_YAW.spec(),
    START_HEIGHT.spec(),
    START_OFFSET_XY.spec(),
    START_YAW.spec(),
    FT_NOISE_FORCE.spec(),
    FT_NOISE_TORQUE.spec(),
    FT_DRIFT_FORCE.spec(),
    FT_DRIFT_TORQUE.spec(),
    FT_LOWPASS.spec(),
    PEG_CHAMFER.spec(),
    HOLE_CHAMFER.spec(),
    JOINT_COULOMB_FRICTION.spec(),
];

/// Driver settings (what [`PARAMS`] resolve to).
#[derive(Clone, Debug, PartialEq)]
pub struct DriverConfig {
    /// Hole perturbation half-range along the hole's x and y [m].
    pub hole_offset_xy_m: f64,
    /// Hole perturbation half-range about the hole axis [rad].
    pub hole_yaw_rad: f64,
    /// Start height of the TCP above the nominal entry [m].
    pub start_height_m: f64,
    /// Start offset half-range along the hole's x and y [m].
    pub start_offset_xy_m: f64,
    /// Start rotation half-range about the hole axis [rad].
    pub start_yaw_rad: f64,
    /// F/T noise std (force) [N].
    pub ft_noise_force_n: f64,
    /// F/T noise std (torque) [Nm].
    pub ft_noise_torque_nm: f64,
    /// F/T bias random-walk rate (force) [N/sqrt(s)].
    pub ft_drift_force: f64,
    /// F/T bias random-walk rate (torque) [Nm/sqrt(s)].
    pub ft_drift_torque: f64,
    /// F/T low-pass cut-off [Hz] (0: off).
    pub ft_lowpass_hz: f64,
    /// Peg tip chamfer [m] overriding the object's when > 0.
    pub peg_chamfer_m: f64,
    /// Hole entry chamfer [m] overriding the object's when > 0.
    pub hole_chamfer_m: f64,
    /// Scale on the identified Coulomb joint friction (0: none).
    pub joint_coulomb_friction: f64,
}

impl Default for DriverConfig {
    fn default() -> Self {
        Self::from_params(&Params::defaults(PARAMS))
    }
}

impl DriverConfig {
    /// Reads the settings (defaults filled in for missing values).
    pub fn from_params(params: &Params) -> Self {
        let mut p = params.clone();
        p.fill_defaults(PARAMS);
        Self {
            hole_offset_xy_m: p.get(HOLE_OFFSET_XY),
            hole_yaw_rad: p.get(HOLE_YAW),
            start_height_m: p.get(START_HEIGHT),
            start_offset_xy_m: p.get(START_OFFSET_XY),
            start_yaw_rad: p.get(START_YAW),
            ft_noise_force_n: p.get(FT_NOISE_FORCE),
            ft_noise_torque_nm: p.get(FT_NOISE_TORQUE),
            ft_drift_force: p.get(FT_DRIFT_FORCE),
            ft_drift_torque: p.get(FT_DRIFT_TORQUE),
            ft_lowpass_hz: p.get(FT_LOWPASS),
            peg_chamfer_m: p.get(PEG_CHAMFER),
            hole_chamfer_m: p.get(HOLE_CHAMFER),
            joint_coulomb_friction: p.get(JOINT_COULOMB_FRICTION),
        }
    }

    /// The scene options these settings ask for.
    pub fn scene_options(&self) -> scene::SceneOptions {
        scene::SceneOptions { joint_friction_scale: self.joint_coulomb_friction }
    }

    /// The object as this driver simulates it: the chamfers set here replace the file's.
    pub fn apply(&self, object: &ObjectSpec) -> Result<ObjectSpec, String> {
        let mut o = object.clone();
        if self.peg_chamfer_m > 0.0 {
            o.peg_chamfer_m = self.peg_chamfer_m;
        }
        if self.hole_chamfer_m > 0.0 {
            o.hole_chamfer_m = self.hole_chamfer_m;
        }
        o.check_chamfers()
            .map_err(|(field, m)| format!("driver parameter {field}: {m} (object '{}')", o.name))?;
        Ok(o)
    }

    /// No perturbation, no start offset, no sensor noise (for tests and pictures).
    pub fn unperturbed() -> Self {
        Self { hole_offset_xy_m: 0.0, hole_yaw_rad: 0.0, ..Self::default() }
    }

    fn check(&self) -> Result<(), String> {
        let vals = [
            ("hole_offset_xy_m", self.hole_offset_xy_m),
            ("hole_yaw_rad", self.hole_yaw_rad),
            ("start_height_m", self.start_height_m),
            ("start_offset_xy_m", self.start_offset_xy_m),
            ("start_yaw_rad", self.start_yaw_rad),
            ("ft_noise_force_n", self.ft_noise_force_n),
            ("ft_noise_torque_nm", self.ft_noise_torque_nm),
            ("ft_drift_force_n_per_sqrt_s", self.ft_drift_force),
            ("ft_drift_torque_nm_per_sqrt_s", self.ft_drift_torque),
            ("ft_lowpass_hz", self.ft_lowpass_hz),
            ("peg_chamfer_m", self.peg_chamfer_m),
            ("hole_chamfer_m", self.hole_chamfer_m),
            ("joint_coulomb_friction", self.joint_coulomb_friction),
        ];
        for (n, v) in vals {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{n} must be a finite number >= 0, got {v}"));
            }
        }
        Ok(())
    }
}

/// Static facts of the simulated Panda.
pub fn driver_info() -> DriverInfo {
    DriverInfo {
        name: "mujoco".to_string(),
        period_s: PERIOD_S,
        torque_limit: JointVector::from_column_slice(&panda::TAU_MAX),
        torque_rate_limit: panda::TAU_RATE_MAX,
        adds_gravity: true,
        simulated: true,
        command_delay_ticks: 0,
    }
}

/// A MuJoCo world: the Panda holding the object's peg above the object's hole.
///
/// Per tick, [`RobotDriver::read`] reports the state at the current simulated time (it runs
/// MuJoCo's position/velocity stage once, which the next step reuses) and [`RobotDriver::write`]
/// rate-limits and clamps the command, adds g(q), holds the torque for 4 substeps of 0.25 ms and
/// averages the contact wrench on the peg over them (the F/T reading of the next `read`).
pub struct MujocoDriver {
    info: DriverInfo,
    object: ObjectSpec,
    config: DriverConfig,
    nominal_hole: Pose,
    true_hole: Pose,
    data: MjData<Box<MjModel>>,
    peg_body: usize,
    hole_mocap: usize,
    peg_geoms: (i32, i32),
    dyn_bodies: Vec<usize>,
    gravity_vec: Vector3<f64>,
    // Per-tick buffers (preallocated; read/write never allocate).
    jacp: [f64; 3 * JOINTS],
    jacr: [f64; 3 * JOINTS],
    mbuf: [f64; JOINTS * JOINTS],
    last_cmd: JointVector,
    last_applied: JointVector,
    gravity: JointVector,
    gravity_fresh: bool,
    stage1_done: bool,
    wrench: Wrench,
    ft_bias: Wrench,
    ft_noise: Wrench,
    rng: ChaCha8Rng,
    ticks: u64,
    warnings0: [i32; 3],
}

fn setup(msg: impl Into<String>) -> DriverError {
    DriverError::Setup(msg.into())
}

impl MujocoDriver {
    /// Builds the world for `object` with the hole nominally at `hole` (base frame).
    pub fn new(object: ObjectSpec, hole: Pose, config: DriverConfig) -> Result<Self, DriverError> {
        config.check().map_err(setup)?;
        let object = config.apply(&object).map_err(setup)?;
        crate::prefilter::install();
        let xml = scene::scene_xml_with(&object, &hole, None, &config.scene_options());
        let model = MjModel::from_xml_string(&xml)
            .map_err(|e| setup(format!("MuJoCo rejected the generated scene: {e:?}")))?;
        let model = Box::new(model);
        let peg_body = model
            .name_to_id(MjtObjBase::mjOBJ_BODY, scene::names::PEG)
            .ok_or_else(|| setup("scene has no peg body"))?;
        let hole_body = model
            .name_to_id(MjtObjBase::mjOBJ_BODY, scene::names::HOLE)
            .ok_or_else(|| setup("scene has no hole body"))?;
        let hole_mocap = usize::try_from(model.body_mocapid()[hole_body])
            .map_err(|_| setup("hole body is not a mocap body"))?;
        if model.ffi().nv as usize != JOINTS {
            return Err(setup(format!("scene has {} degrees of freedom, expected {JOINTS}", model.ffi().nv)));
        }
        let geom_body = model.geom_bodyid();
        let peg_ids: Vec<i32> =
            (0..geom_body.len()).filter(|&g| geom_body[g] as usize == peg_body).map(|g| g as i32).collect();
        let (Some(&lo), Some(&hi)) = (peg_ids.first(), peg_ids.last()) else {
            return Err(setup("peg has no geoms"));
        };
        let masses = model.body_mass();
        let dyn_bodies: Vec<usize> =
            (1..masses.len()).filter(|&b| masses[b] > 0.0 && b != hole_body).collect();
        let g = model.opt().gravity;
        let gravity_vec = Vector3::new(g[0], g[1], g[2]);
        let data = MjData::new(model);
        let mut d = Self {
            info: driver_info(),
            object,
            config,
            nominal_hole: hole,
            true_hole: hole,
            data,
            peg_body,
            hole_mocap,
            peg_geoms: (lo, hi),
            dyn_bodies,
            gravity_vec,
            jacp: [0.0; 3 * JOINTS],
            jacr: [0.0; 3 * JOINTS],
            mbuf: [0.0; JOINTS * JOINTS],
            last_cmd: JointVector::zeros(),
            last_applied: JointVector::zeros(),
            gravity: JointVector::zeros(),
            gravity_fresh: false,
            stage1_done: false,
            wrench: Wrench::zeros(),
            ft_bias: Wrench::zeros(),
            ft_noise: Wrench::zeros(),
            rng: ChaCha8Rng::seed_from_u64(0),
            ticks: 0,
            warnings0: [0; 3],
        };
        d.place(&Pose::identity(), &panda::Q_READY, true)?;
        Ok(d)
    }

    /// The object.
    pub fn object(&self) -> &ObjectSpec {
        &self.object
    }

    /// The nominal hole pose (base frame).
    pub fn nominal_hole(&self) -> &Pose {
        &self.nominal_hole
    }

    /// The hole's true pose this trial (base frame).
    pub fn true_hole(&self) -> &Pose {
        &self.true_hole
    }

    /// The settings.
    pub fn config(&self) -> &DriverConfig {
        &self.config
    }

    /// The MuJoCo model (for tools: export, pictures).
    pub fn model(&self) -> &MjModel {
        self.data.model()
    }

    /// Simulated time since the trial started [s].
    pub fn time(&self) -> f64 {
        self.ticks as f64 * PERIOD_S
    }

    /// The peg (TCP) pose in the base frame, from the simulator's current state.
    pub fn tcp_pose(&self) -> Pose {
        let p = self.data.xpos()[self.peg_body];
        let q = self.data.xquat()[self.peg_body];
        Isometry3::from_parts(
            Translation3::new(p[0], p[1], p[2]),
            UnitQuaternion::new_unchecked(Quaternion::new(q[0], q[1], q[2], q[3])),
        )
    }

    /// The peg (TCP) pose in the true hole frame; its z is the insertion depth.
    pub fn peg_in_hole(&self) -> Pose {
        self.true_hole.inverse() * self.tcp_pose()
    }

    /// Insertion depth of the TCP in the true hole frame [m] (negative above the entry).
    pub fn insertion_depth(&self) -> f64 {
        self.peg_in_hole().translation.z
    }

    /// Geometric wall penetration [m], independent of the engine: how deep any part of the peg's
    /// side within the hole's depth lies inside the hole's walls (or under the top surface around
    /// the hole), from the peg and hole poses.
    pub fn wall_penetration(&self) -> f64 {
        wall_penetration(&self.object, &self.peg_in_hole())
    }

    /// Penetration of the peg's tip into the hole's bottom [m].
    pub fn bottom_penetration(&self) -> f64 {
        let t = self.peg_in_hole();
        let mut worst: f64 = 0.0;
        for s in self.object.profile_samples() {
            let p = t * Point3::new(s[0], s[1], 0.0);
            if self.object.outside_hole(p.x, p.y) == 0.0 {
                worst = worst.max(p.z - self.object.hole_depth_m);
            }
        }
        worst
    }

    /// Potential energy of the arm in gravity [J] (for finite-difference checks of g(q)); needs
    /// the kinematics of the current state (call `read` first).
    pub fn potential_energy(&self) -> f64 {
        let m = self.data.model().body_mass();
        let x = self.data.xipos();
        self.dyn_bodies
            .iter()
            .map(|&b| -m[b] * self.gravity_vec.dot(&Vector3::new(x[b][0], x[b][1], x[b][2])))
            .sum()
    }

    /// The current contacts: (geom1 name, geom2 name, position (base frame), distance) (tools and
    /// tests; allocates).
    pub fn contacts(&self) -> Vec<(String, String, [f64; 3], f64)> {
        let m = self.data.model();
        let name = |g: i32| m.id_to_name(MjtObjBase::mjOBJ_GEOM, g as usize).unwrap_or("?").to_string();
        let n = self.data.ffi().ncon.max(0) as usize;
        self.data.contact().iter().take(n).map(|c| (name(c.geom1), name(c.geom2), c.pos, c.dist)).collect()
    }

    /// Sets the joint state directly (tests, tools), refreshing the kinematics.
    pub fn set_joint_state(&mut self, q: &JointVector, dq: &JointVector) {
        self.data.qpos_mut()[..JOINTS].copy_from_slice(q.as_slice());
        self.data.qvel_mut()[..JOINTS].copy_from_slice(dq.as_slice());
        self.stage1_done = false;
        self.gravity_fresh = false;
    }

    /// Solves the joint configuration putting the TCP at `target` (base frame) by damped least
    /// squares, starting from `q0` with a null-space pull towards it. Not for the 1 kHz path.
    pub fn solve_ik(&mut self, target: &Pose, q0: &[f64; JOINTS]) -> Result<JointVector, DriverError> {
        let q_ready = JointVector::from_column_slice(q0);
        let mut q = q_ready;
        for _ in 0..500 {
            self.data.qpos_mut()[..JOINTS].copy_from_slice(q.as_slice());
            self.data.forward_kinematics();
            let pose = self.tcp_pose();
            let e = pose_error(target, &pose);
            if e.fixed_rows::<3>(0).norm() < 1e-9 && e.fixed_rows::<3>(3).norm() < 1e-8 {
                self.stage1_done = false;
                self.gravity_fresh = false;
                return Ok(q);
            }
            // Damped and pulled towards q0 while far; plain Gauss-Newton close to the target.
            let far = e.norm() > 1e-4;
            let lambda2 = if far { 1e-4 } else { 1e-12 };
            let j = self.tcp_jacobian();
            let jjt = j * j.transpose() + Matrix6::identity() * lambda2;
            let Some(inv) = jjt.try_inverse() else {
                break;
            };
            let jpinv: SMatrix<f64, JOINTS, 6> = j.transpose() * inv;
            let step = jpinv * e;
            let null = if far {
                (JointMatrix::identity() - jpinv * j) * (q_ready - q) * 0.1
            } else {
                JointVector::zeros()
            };
            let mut dq = step + null;
            let n = dq.norm();
            if n > 0.2 {
                dq *= 0.2 / n;
            }
            q += dq;
            for i in 0..JOINTS {
                q[i] = q[i].clamp(panda::Q_MIN[i] + 1e-3, panda::Q_MAX[i] - 1e-3);
            }
        }
        self.stage1_done = false;
        Err(setup(format!(
            "no joint configuration puts the TCP at {:?} (inverse kinematics did not converge); is the hole within the arm's reach?",
            target.translation.vector.as_slice()
        )))
    }

    /// Base-frame Jacobian of the TCP at the current kinematics (allocation-free).
    fn tcp_jacobian(&mut self) -> Jacobian {
        let p = self.data.xpos()[self.peg_body];
        // SAFETY: the buffers hold 3 * nv values (nv == JOINTS, checked in new); the body id is valid.
        unsafe {
            mj_jac(
                self.data.model().ffi(),
                self.data.ffi(),
                self.jacp.as_mut_ptr(),
                self.jacr.as_mut_ptr(),
                &p,
                self.peg_body as i32,
            );
        }
        let mut j = Jacobian::zeros();
        for r in 0..3 {
            for c in 0..JOINTS {
                j[(r, c)] = self.jacp[r * JOINTS + c];
                j[(r + 3, c)] = self.jacr[r * JOINTS + c];
            }
        }
        j
    }

    /// g(q) from the bodies' COM Jacobians (needs the position stage done).
    fn compute_gravity(&mut self) -> JointVector {
        let mut g = JointVector::zeros();
        for &b in &self.dyn_bodies {
            // SAFETY: jacp holds 3 * nv values; b < nbody; a null jacr is allowed by MuJoCo.
            unsafe {
                mj_jacBodyCom(
                    self.data.model().ffi(),
                    self.data.ffi(),
                    self.jacp.as_mut_ptr(),
                    std::ptr::null_mut(),
                    b as i32,
                );
            }
            let m = self.data.model().body_mass()[b];
            let f = -m * self.gravity_vec;
            for c in 0..JOINTS {
                g[c] += self.jacp[c] * f.x + self.jacp[JOINTS + c] * f.y + self.jacp[2 * JOINTS + c] * f.z;
            }
        }
        g
    }

    fn ensure_stage1(&mut self) {
        if !self.stage1_done {
            self.data.step1();
            self.stage1_done = true;
            self.gravity = self.compute_gravity();
            self.gravity_fresh = true;
        }
    }

    /// Resets the world: hole at `hole`, arm at `q` at rest.
    fn place(&mut self, hole: &Pose, q: &[f64; JOINTS], keep_hole: bool) -> Result<(), DriverError> {
        self.data.reset();
        let h = if keep_hole { self.nominal_hole } else { *hole };
        let t = h.translation.vector;
        let r = h.rotation;
        self.data.mocap_pos_mut()[self.hole_mocap] = [t.x, t.y, t.z];
        self.data.mocap_quat_mut()[self.hole_mocap] = [r.w, r.i, r.j, r.k];
        self.data.qpos_mut()[..JOINTS].copy_from_slice(q);
        self.stage1_done = false;
        self.gravity_fresh = false;
        self.ensure_stage1();
        self.last_cmd = JointVector::zeros();
        self.last_applied = self.gravity;
        self.wrench = Wrench::zeros();
        self.ft_bias = Wrench::zeros();
        self.ft_noise = Wrench::zeros();
        self.ticks = 0;
        let w = &self.data.ffi().warning;
        self.warnings0 = [
            w[mjtWarning::mjWARN_BADQPOS as usize].number,
            w[mjtWarning::mjWARN_BADQVEL as usize].number,
            w[mjtWarning::mjWARN_BADQACC as usize].number,
        ];
        Ok(())
    }

    /// Starts a trial with the hole at `hole` and the arm at `q` (tests and tools; the regular
    /// entry point is [`RobotDriver::start_trial`]).
    pub fn start_at(&mut self, hole: &Pose, q: &JointVector, seed: u64) -> Result<(), DriverError> {
        self.true_hole = *hole;
        let mut qa = [0.0; JOINTS];
        qa.copy_from_slice(q.as_slice());
        self.place(hole, &qa, false)?;
        self.rng = ChaCha8Rng::seed_from_u64(seed ^ 0x005e_edf7);
        Ok(())
    }

    fn uniform(&mut self, half: f64) -> f64 {
        (2.0 * self.rng.random::<f64>() - 1.0) * half
    }

    fn gauss(&mut self) -> f64 {
        // Box-Muller; 1 - u keeps the log finite.
        let u1 = 1.0 - self.rng.random::<f64>();
        let u2 = self.rng.random::<f64>();
        (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
    }

    /// Adds the wrench the contacts apply to the peg (TCP frame, about the TCP) to `acc`.
    fn accumulate_contact_wrench(&self, acc: &mut Wrench) {
        let d = &self.data;
        let ncon = d.ffi().ncon.max(0) as usize;
        if ncon == 0 {
            return;
        }
        let p = d.xpos()[self.peg_body];
        let m = d.xmat()[self.peg_body];
        let tcp = Vector3::new(p[0], p[1], p[2]);
        // xmat is row-major: R[r][c] = m[3r + c]; columns are the TCP axes in the base frame.
        let r = Matrix3::new(m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]);
        let (lo, hi) = self.peg_geoms;
        for (i, c) in d.contact().iter().enumerate().take(ncon) {
            let peg1 = (lo..=hi).contains(&c.geom1);
            let peg2 = (lo..=hi).contains(&c.geom2);
            if peg1 == peg2 || c.efc_address < 0 {
                continue;
            }
            let fc = d.contact_force(i);
            let fr = &c.frame;
            // Force in the base frame: contact-frame components along the frame's rows.
            let mut f = Vector3::new(
                fc[0] * fr[0] + fc[1] * fr[3] + fc[2] * fr[6],
                fc[0] * fr[1] + fc[1] * fr[4] + fc[2] * fr[7],
                fc[0] * fr[2] + fc[1] * fr[5] + fc[2] * fr[8],
            );
            let mut t = Vector3::new(
                fc[3] * fr[0] + fc[4] * fr[3] + fc[5] * fr[6],
                fc[3] * fr[1] + fc[4] * fr[4] + fc[5] * fr[7],
                fc[3] * fr[2] + fc[4] * fr[5] + fc[5] * fr[8],
            );
            // mj_contactForce gives the force on geom2; the peg as geom1 gets the opposite.
            if peg1 {
                f = -f;
                t = -t;
            }
            let arm = Vector3::new(c.pos[0], c.pos[1], c.pos[2]) - tcp;
            let tau = arm.cross(&f) + t;
            let fl = r.transpose() * f;
            let tl = r.transpose() * tau;
            acc[0] += fl.x;
            acc[1] += fl.y;
            acc[2] += fl.z;
            acc[3] += tl.x;
            acc[4] += tl.y;
            acc[5] += tl.z;
        }
    }

    fn check_health(&self) -> Result<(), DriverError> {
        let w = &self.data.ffi().warning;
        let now = [
            w[mjtWarning::mjWARN_BADQPOS as usize].number,
            w[mjtWarning::mjWARN_BADQVEL as usize].number,
            w[mjtWarning::mjWARN_BADQACC as usize].number,
        ];
        if now != self.warnings0 {
            return Err(DriverError::Fault(
                "simulation diverged (MuJoCo reported a bad position, velocity or acceleration)".into(),
            ));
        }
        if self.data.qpos().iter().chain(self.data.qvel()).any(|v| !v.is_finite()) {
            return Err(DriverError::Fault("simulation diverged (non-finite joint state)".into()));
        }
        Ok(())
    }
}

impl RobotDriver for MujocoDriver {
    fn info(&self) -> &DriverInfo {
        &self.info
    }

    fn start_trial(&mut self, seed: u64) -> Result<TrialSetup, DriverError> {
        self.rng = ChaCha8Rng::seed_from_u64(seed ^ 0x7ac0_d1ff);
        let c = self.config.clone();
        let hx = self.uniform(c.hole_offset_xy_m);
        let hy = self.uniform(c.hole_offset_xy_m);
        let hyaw = self.uniform(c.hole_yaw_rad);
        let sx = self.uniform(c.start_offset_xy_m);
        let sy = self.uniform(c.start_offset_xy_m);
        let syaw = self.uniform(c.start_yaw_rad);
        let true_hole = self.nominal_hole
            * Isometry3::from_parts(
                Translation3::new(hx, hy, 0.0),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), hyaw),
            );
        let target = self.nominal_hole
            * Isometry3::from_parts(
                Translation3::new(sx, sy, -c.start_height_m),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), syaw),
            );
        // Keep the hole out of the way of the IK: place it first (IK only uses kinematics).
        let q = self.solve_ik(&target, &panda::Q_READY)?;
        let rng = self.rng.clone();
        self.start_at(&true_hole, &q, 0)?;
        self.rng = rng;
        Ok(TrialSetup { true_hole: Some(true_hole) })
    }

    fn read(&mut self, state: &mut RobotState, model: &mut RobotModel) -> Result<(), DriverError> {
        self.ensure_stage1();
        let qp = self.data.qpos();
        let qv = self.data.qvel();
        for i in 0..JOINTS {
            state.q[i] = qp[i];
            state.dq[i] = qv[i];
        }
        let pose = self.tcp_pose();
        let j = self.tcp_jacobian();
        state.time_s = self.time();
        state.pose = pose;
        state.twist = j * state.dq;
        state.tau_measured = self.last_applied;
        state.external_wrench = self.wrench + self.ft_bias + self.ft_noise;

        self.data.full_m(&mut self.mbuf).map_err(|e| DriverError::Fault(format!("mass matrix: {e:?}")))?;
        model.mass = JointMatrix::from_row_slice(&self.mbuf);
        model.gravity = self.gravity;
        for (i, b) in self.data.qfrc_bias().iter().take(JOINTS).enumerate() {
            model.coriolis[i] = b - self.gravity[i];
        }
        model.jacobian = j;
        let rt = pose.rotation.to_rotation_matrix().into_inner().transpose();
        let mut bj = Jacobian::zeros();
        bj.fixed_view_mut::<3, JOINTS>(0, 0).copy_from(&(rt * j.fixed_view::<3, JOINTS>(0, 0)));
        bj.fixed_view_mut::<3, JOINTS>(3, 0).copy_from(&(rt * j.fixed_view::<3, JOINTS>(3, 0)));
        model.body_jacobian = bj;
        Ok(())
    }

    fn write(&mut self, tau: &JointVector) -> Result<(), DriverError> {
        if tau.iter().any(|v| !v.is_finite()) {
            return Err(DriverError::Fault("commanded torque is not finite".into()));
        }
        if !self.gravity_fresh || !self.stage1_done {
            self.ensure_stage1();
        }
        let step = self.info.torque_rate_limit * self.info.period_s;
        let mut total = JointVector::zeros();
        for i in 0..JOINTS {
            let lim = self.info.torque_limit[i];
            let c = tau[i].clamp(self.last_cmd[i] - step, self.last_cmd[i] + step).clamp(-lim, lim);
            self.last_cmd[i] = c;
            total[i] = (c + self.gravity[i]).clamp(-lim, lim);
        }
        self.last_applied = total;
        self.data.qfrc_applied_mut()[..JOINTS].copy_from_slice(total.as_slice());

        let mut acc = Wrench::zeros();
        for s in 0..SUBSTEPS {
            if s == 0 {
                self.data.step2();
            } else {
                self.data.step();
            }
            self.accumulate_contact_wrench(&mut acc);
        }
        self.stage1_done = false;
        self.gravity_fresh = false;
        let raw = acc / SUBSTEPS as f64;
        if self.config.ft_lowpass_hz > 0.0 {
            let a = 1.0 - (-2.0 * PI * self.config.ft_lowpass_hz * PERIOD_S).exp();
            self.wrench += (raw - self.wrench) * a;
        } else {
            self.wrench = raw;
        }
        self.ticks += 1;

        // Sensor model: bias random walk and white noise, drawn once per tick.
        let c = &self.config;
        let (nf, nt, df, dt) =
            (c.ft_noise_force_n, c.ft_noise_torque_nm, c.ft_drift_force, c.ft_drift_torque);
        if nf > 0.0 || nt > 0.0 || df > 0.0 || dt > 0.0 {
            let sq = PERIOD_S.sqrt();
            for k in 0..6 {
                let (n, d) = if k < 3 { (nf, df) } else { (nt, dt) };
                let a = self.gauss();
                let b = self.gauss();
                self.ft_bias[k] += d * sq * a;
                self.ft_noise[k] = n * b;
            }
        }
        self.check_health()
    }

    fn finish_trial(&mut self) {
        self.last_cmd = JointVector::zeros();
    }
}

/// Geometric wall penetration of a peg at `peg` (pose in the hole frame) [m]: for points on the
/// peg's side (generator lines through the profile's boundary samples) between the entry and the
/// bottom, the depth inside the solid: min(lateral distance to the hole region, depth below the
/// top surface).
pub fn wall_penetration(object: &ObjectSpec, peg: &Pose) -> f64 {
    let depth = object.hole_depth_m;
    let mut worst: f64 = 0.0;
    for s in object.profile_samples() {
        let a = peg * Point3::new(s[0], s[1], 0.0);
        let b = peg * Point3::new(s[0], s[1], -object.length_m);
        // Clip the segment a-b to z in [0, depth].
        let (za, zb) = (a.z, b.z);
        let (lo, hi) = (za.min(zb), za.max(zb));
        if hi <= 0.0 || lo >= depth {
            continue;
        }
        let t_of = |z: f64| if (zb - za).abs() < 1e-15 { 0.0 } else { (z - za) / (zb - za) };
        let (mut t0, mut t1) = (t_of(lo.max(0.0)), t_of(hi.min(depth)));
        if t0 > t1 {
            std::mem::swap(&mut t0, &mut t1);
        }
        const N: usize = 8;
        for k in 0..=N {
            let t = t0 + (t1 - t0) * k as f64 / N as f64;
            let p = a + (b - a) * t;
            if p.z <= 0.0 || p.z > depth {
                continue;
            }
            let lateral = object.outside_hole(p.x, p.y);
            worst = worst.max(lateral.min(p.z));
        }
    }
    worst
}

/// Six-vector helper for tests: a wrench from force and torque.
pub fn wrench(f: Vector3<f64>, t: Vector3<f64>) -> Wrench {
    Vector6::new(f.x, f.y, f.z, t.x, t.y, t.z)
}
