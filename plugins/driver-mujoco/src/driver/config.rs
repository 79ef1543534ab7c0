//! The driver's parameters ([`PARAMS`]), the settings they resolve to ([`DriverConfig`]) and the
//! simulated Panda's static facts ([`driver_info`]).

use crate::object::ObjectSpec;
use crate::panda;
use crate::scene;
use std::f64::consts::PI;
use tacdiff_core::driver::DriverInfo;
use tacdiff_core::params::{Param, ParamSpec, Params};
use tacdiff_core::spatial::JointVector;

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

const GRASP_FORCE: Param<f64> = Param::scalar(
    "grasp_force_n",
    "N",
    0.0,
    0.0,
    140.0,
    "Grasp: force each finger presses on the peg; with it the peg turns in the fingers once the torque about its axis exceeds grasp_friction * grasp_force_n * the peg's width (0: welded to the hand; the Franka Hand's continuous grasp force is 70 N)",
);
const GRASP_FRICTION: Param<f64> = Param::scalar(
    "grasp_friction",
    "1",
    0.3,
    0.0,
    2.0,
    "Grasp: Coulomb friction between the finger pads and the peg (used when grasp_force_n > 0; 0.3 is the scene's part friction, an assumption: no measurement of the Franka fingertips was found)",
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
    GRASP_FORCE.spec(),
    GRASP_FRICTION.spec(),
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
    /// Force of each finger on the peg [N] (0: the peg is welded to the hand).
    pub grasp_force_n: f64,
    /// Friction coefficient between finger pads and peg.
    pub grasp_friction: f64,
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
            grasp_force_n: p.get(GRASP_FORCE),
            grasp_friction: p.get(GRASP_FRICTION),
        }
    }

    /// The scene options these settings ask for, for `object` (its width sets the lever of
    /// the grasp's friction).
    pub fn scene_options(&self, object: &ObjectSpec) -> scene::SceneOptions {
        scene::SceneOptions {
            joint_friction_scale: self.joint_coulomb_friction,
            grasp_yaw_slip_nm: self.grasp_yaw_slip_nm(object),
        }
    }

    /// Torque about the peg's axis at which it turns in the fingers [Nm] (0: welded). Two pads
    /// across the peg's width w, each pressing with F_g, slide in opposite directions when the
    /// peg turns: mu F_g w/2 each, about the axis (point contacts at the faces' centres; a pad's
    /// extent along the face only adds to it).
    pub fn grasp_yaw_slip_nm(&self, object: &ObjectSpec) -> f64 {
        self.grasp_friction * self.grasp_force_n * object.min_width()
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

    pub(super) fn check(&self) -> Result<(), String> {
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
            ("grasp_force_n", self.grasp_force_n),
            ("grasp_friction", self.grasp_friction),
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
