//! The simulated, torque-controlled Panda: [`MujocoDriver`] implements the core's
//! [`RobotDriver`]. Its parts: the settings ([`config`]), the arm's kinematics and g(q)
//! ([`kinematics`]), the F/T sensor model ([`sensing`]) and geometric penetration checks
//! ([`penetration`]).

mod config;
mod kinematics;
mod penetration;
mod sensing;

pub(crate) use config::OBJECT_FILE;
pub use config::{DriverConfig, PARAMS, PERIOD_S, driver_info};
pub use penetration::wall_penetration;

use crate::object::ObjectSpec;
use crate::panda;
use crate::scene::{self, SUBSTEPS};
use mujoco_rs::mujoco_c::mjtWarning;
use mujoco_rs::prelude::{MjData, MjModel, MjtObjBase};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3, Vector6};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tacdiff_core::driver::{DriverError, DriverInfo, RobotDriver, TrialSetup};
use tacdiff_core::robot::{RobotModel, RobotState};
use tacdiff_core::spatial::{JOINTS, Jacobian, JointMatrix, JointVector, Pose, Wrench};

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
    /// The peg's body (its frame: where the peg really is).
    peg_body: usize,
    /// The nominal TCP: the frame the arm's kinematics reports (the peg's body when the peg is
    /// welded to the hand; the grip frame when it can turn in the fingers).
    tcp_body: usize,
    /// MuJoCo's degrees of freedom: the arm's, plus the grasp's yaw when it can slip.
    nv: usize,
    hole_mocap: usize,
    peg_geoms: (i32, i32),
    dyn_bodies: Vec<usize>,
    gravity_vec: Vector3<f64>,
    // Per-tick buffers (preallocated; read/write never allocate), sized for the largest scene.
    jacp: [f64; 3 * MAX_DOF],
    jacr: [f64; 3 * MAX_DOF],
    mbuf: [f64; MAX_DOF * MAX_DOF],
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

/// Degrees of freedom of the largest scene: the arm's 7 and the grasp's yaw.
const MAX_DOF: usize = JOINTS + 1;

pub(super) fn setup(msg: impl Into<String>) -> DriverError {
    DriverError::Setup(msg.into())
}

impl MujocoDriver {
    /// Builds the world for `object` with the hole nominally at `hole` (base frame).
    pub fn new(object: ObjectSpec, hole: Pose, config: DriverConfig) -> Result<Self, DriverError> {
        config.check().map_err(setup)?;
        let object = config.apply(&object).map_err(setup)?;
        crate::prefilter::install();
        let xml = scene::scene_xml_with(&object, &hole, None, &config.scene_options(&object));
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
        let slips = model.name_to_id(MjtObjBase::mjOBJ_JOINT, scene::GRASP_YAW_JOINT).is_some();
        let nv = model.ffi().nv as usize;
        let expected = if slips { JOINTS + 1 } else { JOINTS };
        if nv != expected {
            return Err(setup(format!("scene has {nv} degrees of freedom, expected {expected}")));
        }
        let tcp_body = if slips {
            model
                .name_to_id(MjtObjBase::mjOBJ_BODY, scene::GRIP_BODY)
                .ok_or_else(|| setup("scene has a grasp joint but no grip body"))?
        } else {
            peg_body
        };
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
            tcp_body,
            nv,
            hole_mocap,
            peg_geoms: (lo, hi),
            dyn_bodies,
            gravity_vec,
            jacp: [0.0; 3 * MAX_DOF],
            jacr: [0.0; 3 * MAX_DOF],
            mbuf: [0.0; MAX_DOF * MAX_DOF],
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

    /// The TCP pose in the base frame as the arm's kinematics gives it (what the robot
    /// reports), from the simulator's current state.
    pub fn tcp_pose(&self) -> Pose {
        self.body_pose(self.tcp_body)
    }

    /// The peg's true pose in the base frame: the TCP's, turned by the slip in the fingers
    /// when the grasp can slip (`grasp_force_n`).
    pub fn peg_pose(&self) -> Pose {
        self.body_pose(self.peg_body)
    }

    fn body_pose(&self, body: usize) -> Pose {
        let p = self.data.xpos()[body];
        let q = self.data.xquat()[body];
        Isometry3::from_parts(
            Translation3::new(p[0], p[1], p[2]),
            UnitQuaternion::new_unchecked(Quaternion::new(q[0], q[1], q[2], q[3])),
        )
    }

    /// The peg's true pose in the true hole frame; its z is the insertion depth.
    pub fn peg_in_hole(&self) -> Pose {
        self.true_hole.inverse() * self.peg_pose()
    }

    /// Insertion depth of the peg's tip in the true hole frame [m] (negative above the entry;
    /// the TCP's too: the grasp turns the peg about the TCP's axis only).
    pub fn insertion_depth(&self) -> f64 {
        self.peg_in_hole().translation.z
    }

    /// Sets the joint state directly (tests, tools), refreshing the kinematics.
    pub fn set_joint_state(&mut self, q: &JointVector, dq: &JointVector) {
        self.data.qpos_mut()[..JOINTS].copy_from_slice(q.as_slice());
        self.data.qvel_mut()[..JOINTS].copy_from_slice(dq.as_slice());
        self.stage1_done = false;
        self.gravity_fresh = false;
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

        let nv = self.nv;
        self.data
            .full_m(&mut self.mbuf[..nv * nv])
            .map_err(|e| DriverError::Fault(format!("mass matrix: {e:?}")))?;
        // The arm's block: the grasp's yaw (the peg's own inertia about its axis) is not the arm's.
        model.mass = JointMatrix::from_fn(|r, c| self.mbuf[r * nv + c]);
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
        self.ticks += 1;
        self.sense(acc / SUBSTEPS as f64);
        self.check_health()
    }

    fn finish_trial(&mut self) {
        self.last_cmd = JointVector::zeros();
    }

    fn held_part_pose(&self) -> Option<Pose> {
        // Only a grasp that can slip puts the peg anywhere but at the reported TCP.
        (self.tcp_body != self.peg_body).then(|| self.peg_pose())
    }
}

/// Six-vector helper for tests: a wrench from force and torque.
pub fn wrench(f: Vector3<f64>, t: Vector3<f64>) -> Wrench {
    Vector6::new(f.x, f.y, f.z, t.x, t.y, t.z)
}
