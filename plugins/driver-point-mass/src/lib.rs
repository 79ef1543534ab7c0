//! `point_mass`: a free 6-DoF rigid body whose "joints" are its Cartesian coordinates, over a
//! table with a square hole, contact at the tool point only.
//!
//! It is no substitute for the MuJoCo Panda (no arm, no wall contact, no jamming): it exists so
//! that trees, primitives, the executor and the CLI can be exercised in milliseconds without a
//! physics engine. The seven "joints" are (x, y, z, rx, ry, rz, spare): the Jacobian is [I6 | 0],
//! the mass matrix diag(m, m, m, I, I, I, 1), no gravity, no Coriolis terms.
#![warn(missing_docs)]

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tacdiff_core::driver::{DriverContext, DriverError, DriverFactory, DriverInfo, RobotDriver, TrialSetup};
use tacdiff_core::nalgebra::{Matrix3, Translation3, UnitQuaternion, Vector3};
use tacdiff_core::params::{Param, ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::robot::{RobotModel, RobotState};
use tacdiff_core::spatial::{Jacobian, JointMatrix, JointVector, Pose, Wrench};

/// Substeps per 1 ms tick (semi-implicit Euler).
const SUBSTEPS: usize = 10;

/// The driver.
pub struct PointMass {
    info: DriverInfo,
    mass_kg: f64,
    inertia: f64,
    hole_half_width_m: f64,
    hole_depth_m: f64,
    contact_stiffness: f64,
    start_height_m: f64,
    perturb_m: f64,
    offset: [f64; 2],
    nominal_hole: Pose,
    hole: Pose,
    position: Vector3<f64>,
    rotation: UnitQuaternion<f64>,
    velocity: Vector3<f64>,
    angular: Vector3<f64>,
    contact: Vector3<f64>,
    tau: JointVector,
    time_s: f64,
}

impl PointMass {
    /// A driver with the given parameters around `hole`.
    pub fn new(params: &Params, hole: Pose) -> Self {
        Self {
            info: DriverInfo {
                name: "point_mass".into(),
                period_s: 0.001,
                torque_limit: JointVector::from_column_slice(&[200.0, 200.0, 200.0, 20.0, 20.0, 20.0, 1.0]),
                torque_rate_limit: 100_000.0,
                adds_gravity: false,
                simulated: true,
                command_delay_ticks: 0,
            },
            mass_kg: params.get(MASS),
            inertia: params.get(INERTIA),
            hole_half_width_m: 0.5 * params.get(HOLE_WIDTH),
            hole_depth_m: params.get(HOLE_DEPTH),
            contact_stiffness: params.get(CONTACT_STIFFNESS),
            start_height_m: params.get(START_HEIGHT),
            perturb_m: params.get(PERTURBATION),
            offset: params.get(HOLE_OFFSET),
            nominal_hole: hole,
            hole,
            position: Vector3::zeros(),
            rotation: hole.rotation,
            velocity: Vector3::zeros(),
            angular: Vector3::zeros(),
            contact: Vector3::zeros(),
            tau: JointVector::zeros(),
            time_s: 0.0,
        }
    }

    /// Contact force on the tool point in the base frame [N].
    fn contact_force(&self, p: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
        let local = self.hole.inverse_transform_point(&(*p).into());
        let inside = local.x.abs() < self.hole_half_width_m && local.y.abs() < self.hole_half_width_m;
        let floor = if inside { self.hole_depth_m } else { 0.0 };
        let penetration = local.z - floor;
        if penetration <= 0.0 {
            return Vector3::zeros();
        }
        // Spring-damper along the hole axis, pushing back out of the surface.
        let axis = self.hole.rotation * Vector3::z();
        let vn = axis.dot(v);
        let damping = 2.0 * (self.contact_stiffness * self.mass_kg).sqrt();
        let f = (self.contact_stiffness * penetration + damping * vn).max(0.0);
        -axis * f
    }
}

impl RobotDriver for PointMass {
    fn info(&self) -> &DriverInfo {
        &self.info
    }

    fn start_trial(&mut self, seed: u64) -> Result<TrialSetup, DriverError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (dx, dy) = if self.perturb_m > 0.0 {
            (
                rng.random_range(-self.perturb_m..=self.perturb_m),
                rng.random_range(-self.perturb_m..=self.perturb_m),
            )
        } else {
            (0.0, 0.0)
        };
        self.hole = self.nominal_hole * Translation3::new(self.offset[0] + dx, self.offset[1] + dy, 0.0);
        let start = self.nominal_hole * Translation3::new(0.0, 0.0, -self.start_height_m);
        self.position = start.translation.vector;
        self.rotation = self.nominal_hole.rotation;
        self.velocity = Vector3::zeros();
        self.angular = Vector3::zeros();
        self.contact = Vector3::zeros();
        self.tau = JointVector::zeros();
        self.time_s = 0.0;
        Ok(TrialSetup { true_hole: Some(self.hole) })
    }

    fn read(&mut self, state: &mut RobotState, model: &mut RobotModel) -> Result<(), DriverError> {
        let rv = self.rotation.scaled_axis();
        state.time_s = self.time_s;
        state.q = JointVector::from_column_slice(&[
            self.position.x,
            self.position.y,
            self.position.z,
            rv.x,
            rv.y,
            rv.z,
            0.0,
        ]);
        state.dq = JointVector::from_column_slice(&[
            self.velocity.x,
            self.velocity.y,
            self.velocity.z,
            self.angular.x,
            self.angular.y,
            self.angular.z,
            0.0,
        ]);
        state.tau_measured = self.tau;
        state.pose = Pose::from_parts(Translation3::from(self.position), self.rotation);
        state.twist = Wrench::from_column_slice(&state.dq.as_slice()[..6]);
        let r_t = self.rotation.to_rotation_matrix().matrix().transpose();
        let f_tcp = r_t * self.contact;
        state.external_wrench = Wrench::new(f_tcp.x, f_tcp.y, f_tcp.z, 0.0, 0.0, 0.0);
        let mut j = Jacobian::zeros();
        for i in 0..6 {
            j[(i, i)] = 1.0;
        }
        model.jacobian = j;
        let mut jb = Jacobian::zeros();
        let r_t: Matrix3<f64> = r_t;
        jb.fixed_view_mut::<3, 3>(0, 0).copy_from(&r_t);
        jb.fixed_view_mut::<3, 3>(3, 3).copy_from(&r_t);
        model.body_jacobian = jb;
        model.mass = JointMatrix::from_diagonal(&JointVector::from_column_slice(&[
            self.mass_kg,
            self.mass_kg,
            self.mass_kg,
            self.inertia,
            self.inertia,
            self.inertia,
            1.0,
        ]));
        model.coriolis = JointVector::zeros();
        model.gravity = JointVector::zeros();
        Ok(())
    }

    fn write(&mut self, tau: &JointVector) -> Result<(), DriverError> {
        if tau.iter().any(|t| !t.is_finite()) {
            return Err(DriverError::Fault("non-finite torque command".into()));
        }
        self.tau = *tau;
        let dt = self.info.period_s / SUBSTEPS as f64;
        let force = Vector3::new(tau[0], tau[1], tau[2]);
        let torque = Vector3::new(tau[3], tau[4], tau[5]);
        for _ in 0..SUBSTEPS {
            self.contact = self.contact_force(&self.position, &self.velocity);
            self.velocity += (force + self.contact) / self.mass_kg * dt;
            self.angular += torque / self.inertia * dt;
            self.position += self.velocity * dt;
            self.rotation = UnitQuaternion::from_scaled_axis(self.angular * dt) * self.rotation;
        }
        self.time_s += self.info.period_s;
        Ok(())
    }
}

const MASS: Param<f64> = Param::scalar("mass_kg", "kg", 2.0, 0.01, 100.0, "mass of the body");
const INERTIA: Param<f64> =
    Param::scalar("inertia_kg_m2", "kg m^2", 0.02, 1e-5, 10.0, "rotational inertia about each axis");
const HOLE_WIDTH: Param<f64> = Param::scalar("hole_width_m", "m", 0.01, 0.0, 1.0, "side of the square hole");
const HOLE_DEPTH: Param<f64> = Param::scalar("hole_depth_m", "m", 0.05, 0.0, 1.0, "depth of the hole");
const CONTACT_STIFFNESS: Param<f64> = Param::scalar(
    "contact_stiffness_n_m",
    "N/m",
    20_000.0,
    1.0,
    1e7,
    "stiffness of the table and hole bottom",
);
const START_HEIGHT: Param<f64> = Param::scalar(
    "start_height_m",
    "m",
    0.05,
    0.0,
    1.0,
    "start height of the tool point above the nominal hole",
);
const PERTURBATION: Param<f64> = Param::scalar(
    "perturbation_m",
    "m",
    0.0,
    0.0,
    0.1,
    "uniform +- shift of the true hole in x and y, per seed",
);
const HOLE_OFFSET: Param<[f64; 2]> = Param::vector(
    "hole_offset_m",
    "m",
    &[0.0, 0.0],
    -0.1,
    0.1,
    "fixed shift of the true hole (x, y, hole frame)",
);

const PARAMS: &[ParamSpec] = &[
    MASS.spec(),
    INERTIA.spec(),
    HOLE_WIDTH.spec(),
    HOLE_DEPTH.spec(),
    CONTACT_STIFFNESS.spec(),
    START_HEIGHT.spec(),
    PERTURBATION.spec(),
    HOLE_OFFSET.spec(),
];

/// Factory registered as `point_mass`.
#[derive(Debug, Default)]
pub struct PointMassFactory;

impl DriverFactory for PointMassFactory {
    fn name(&self) -> &str {
        "point_mass"
    }
    fn description(&self) -> &str {
        "6-DoF rigid body over a table with a square hole (no arm, no physics engine): for trying trees"
    }
    fn params(&self) -> &[ParamSpec] {
        PARAMS
    }
    fn create(&self, params: &Params, context: &DriverContext) -> Result<Box<dyn RobotDriver>, PluginError> {
        Ok(Box::new(PointMass::new(params, context.hole)))
    }
}
