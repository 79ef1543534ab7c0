//! MuJoCo simulation driver for tacdiff: a torque-controlled Franka Panda (written here as MJCF
//! from its published modified-DH kinematics and the Gaz et al. 2019 dynamics) holding a peg
//! above a tight-clearance hole, both generated from an object YAML file (`trees/objects/`).
//!
//! - [`MujocoDriverFactory`] is the plugin (`driver: {plugin: mujoco}`); it builds a
//!   [`MujocoDriver`], which implements the core's `RobotDriver` at 1 kHz (4 MuJoCo substeps of
//!   0.25 ms per tick, stiff contacts: `solref 0.0005 1`, `solimp 0.99 0.999 0.0001`, elliptic
//!   cone, multi-point CCD for round and mesh pegs, convex-collision tolerance 1e-10 m). An exact
//!   separating-axis pre-filter ([`prefilter`]) skips cylinder-box pairs that cannot touch, which
//!   cuts the round pegs' tick cost about threefold without changing the simulation.
//! - Like the real Franka, the driver adds gravity compensation g(q) to the commanded torque
//!   itself (`DriverInfo::adds_gravity == true`); it also enforces the torque (87/12 Nm) and
//!   torque-rate (1000 Nm/s) limits.
//! - Conventions: `RobotState::pose` is the TCP (the centre of the peg's bottom face) in the base
//!   frame, z along the peg out of the gripper; `external_wrench` is the contact wrench on the peg
//!   in the TCP frame about the TCP (a gravity-compensated wrist F/T reading, averaged over the
//!   tick's substeps), with optional seeded noise and bias drift. With `grasp_force_n` set the
//!   peg can turn in the fingers about its axis: `RobotState::pose` stays the hand's TCP (what the
//!   arm's kinematics gives, as on the robot), `external_wrench` is read in that frame, and
//!   `RobotDriver::held_part_pose` reports where the peg really is (success is judged on it).
//! - [`export_scene`] writes the generated MJCF for MuJoCo's own tools; [`snapshot_png`] draws a
//!   side view of a trial's state.
//!
//! The MuJoCo library comes from `.ci/setup-mujoco.sh` (PyPI wheel `mujoco==3.17.0` in
//! `.runtime/mujoco/`); `.cargo/config.toml` points the build at it and this crate's build script
//! adds an rpath, so nothing needs LD_LIBRARY_PATH.

pub mod driver;
pub mod object;
pub mod panda;
pub mod prefilter;
pub mod scene;
pub mod snapshot;
pub mod testkit;

pub use driver::{DriverConfig, MujocoDriver, PARAMS, driver_info, wall_penetration};
pub use object::{ObjectError, ObjectSpec, Profile};
pub use snapshot::{side_view_png, snapshot_png};

use std::path::{Path, PathBuf};
use tacdiff_core::driver::{DriverContext, DriverFactory, RobotDriver};
use tacdiff_core::params::{ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::spatial::{JointVector, Pose};

/// Errors of the public helpers (scene export, pictures).
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The object file is bad.
    #[error("{0}")]
    Object(#[from] ObjectError),
    /// The driver or MuJoCo failed.
    #[error("{0}")]
    Driver(#[from] tacdiff_core::driver::DriverError),
    /// Writing or drawing failed.
    #[error("{0}")]
    Io(String),
}

/// The `mujoco` driver plugin.
#[derive(Clone, Copy, Debug, Default)]
pub struct MujocoDriverFactory;

impl MujocoDriverFactory {
    /// The factory.
    pub fn new() -> Self {
        Self
    }
}

/// Which object file a task uses: the context's, else the `object_file` parameter.
fn object_path(params: &Params, context: &DriverContext) -> Result<PathBuf, PluginError> {
    if let Some(p) = &context.object_file {
        return Ok(p.clone());
    }
    let t = params.get(driver::OBJECT_FILE);
    if t.is_empty() {
        return Err(PluginError::Params(
            "the mujoco driver needs an object: name one in the task (object: trees/objects/cuboid.yaml) or set the driver's object_file".into(),
        ));
    }
    Ok(PathBuf::from(t))
}

impl DriverFactory for MujocoDriverFactory {
    fn name(&self) -> &str {
        "mujoco"
    }

    fn description(&self) -> &str {
        "MuJoCo simulation: torque-controlled Panda (adds gravity), peg and hole from the object YAML, F/T sensing, seeded hole perturbation"
    }

    fn params(&self) -> &[ParamSpec] {
        PARAMS
    }

    fn create(&self, params: &Params, context: &DriverContext) -> Result<Box<dyn RobotDriver>, PluginError> {
        let path = object_path(params, context)?;
        let object = ObjectSpec::from_file(&path).map_err(|e| PluginError::Params(e.to_string()))?;
        let config = DriverConfig::from_params(params);
        let driver = MujocoDriver::new(object, context.hole, config).map_err(PluginError::from_cause)?;
        Ok(Box::new(driver))
    }
}

/// The generated MJCF of a task's scene: the arm at its start configuration (keyframe `start`,
/// TCP `start_height_m` above the nominal hole) and the hole at its nominal pose. Loadable by
/// MuJoCo's own tools (`python -m mujoco.viewer --mjcf=scene.xml`, `mujoco.MjModel.from_xml_path`).
pub fn export_scene(object_file: &Path, hole: &Pose, params: &Params) -> Result<String, SceneError> {
    let object = ObjectSpec::from_file(object_file)?;
    export_scene_for(&object, hole, params)
}

/// A task's scene as trial `seed` of this driver starts it: the hole at that trial's perturbed
/// pose and the arm (keyframe `start`) at that trial's start configuration. For running the
/// same trials on another simulator that loads MJCF (franka-sim), which cannot re-seed the hole
/// itself. Returns the MJCF and the start configuration [rad].
pub fn export_scene_seeded(
    object_file: &Path,
    hole: &Pose,
    params: &Params,
    seed: u64,
) -> Result<(String, [f64; 7]), SceneError> {
    use tacdiff_core::robot::{RobotModel, RobotState};
    let object = ObjectSpec::from_file(object_file)?;
    let config = DriverConfig::from_params(params);
    let mut d = MujocoDriver::new(object.clone(), *hole, config.clone())?;
    let object = d.object().clone();
    let setup = d.start_trial(seed)?;
    let true_hole = setup.true_hole.unwrap_or(*hole);
    let (mut state, mut model) = (RobotState::default(), RobotModel::default());
    d.read(&mut state, &mut model)?;
    let mut qa = [0.0; 7];
    qa.copy_from_slice(state.q.as_slice());
    Ok((scene::scene_xml_with(&object, &true_hole, Some(&qa), &config.scene_options(&object)), qa))
}

/// [`export_scene`] for an already loaded object.
pub fn export_scene_for(object: &ObjectSpec, hole: &Pose, params: &Params) -> Result<String, SceneError> {
    let config = DriverConfig::from_params(params);
    let height = config.start_height_m;
    let object =
        &config.apply(object).map_err(|e| SceneError::Driver(tacdiff_core::driver::DriverError::Setup(e)))?;
    let mut d = MujocoDriver::new(object.clone(), *hole, DriverConfig::unperturbed())?;
    let target = *hole * nalgebra::Translation3::new(0.0, 0.0, -height);
    let q: JointVector = d.solve_ik(&target, &panda::Q_READY)?;
    let mut qa = [0.0; 7];
    qa.copy_from_slice(q.as_slice());
    Ok(scene::scene_xml_with(object, hole, Some(&qa), &config.scene_options(object)))
}
