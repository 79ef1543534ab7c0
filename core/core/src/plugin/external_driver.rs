//! External drivers: a [`RobotDriver`] over a library's [`DriverVTable`]. The state crosses the
//! boundary in one fixed-size [`DriverState`] the adapter owns, so a tick allocates nothing.

use super::external::{read_error, status_error};
use super::external_params::{declared, values};
use super::external_pose::{pose, quaternion};
use crate::driver::{DriverContext, DriverError, DriverFactory, DriverInfo, RobotDriver, TrialSetup};
use crate::params::{ParamSpec, Params};
use crate::plugin::{ExternalLibrary, PluginError};
use crate::robot::{RobotModel, RobotState};
use crate::spatial::{Jacobian, JointMatrix, JointVector, Twist, Wrench};
use std::ffi::c_void;
use tacdiff_abi::{DriverState, DriverVTable, STATUS_OK};

/// A driver library, registered under its name.
pub struct ExternalDriverFactory {
    lib: ExternalLibrary,
    params: &'static [ParamSpec],
}

impl ExternalDriverFactory {
    /// Reads the parameter table of a loaded driver library.
    pub fn new(lib: ExternalLibrary, path: &std::path::Path) -> Result<Self, PluginError> {
        // SAFETY: checked kind DRIVER at load, so the vtable is a DriverVTable.
        let vt = unsafe { &*lib.vtable_ptr().cast::<DriverVTable>() };
        let params = declared(vt.params, vt.param_count)
            .map_err(|reason| PluginError::Load { path: path.display().to_string(), reason })?;
        Ok(Self { lib, params })
    }

    fn vt(&self) -> &DriverVTable {
        // SAFETY: as in `new`.
        unsafe { &*self.lib.vtable_ptr().cast::<DriverVTable>() }
    }
}

impl DriverFactory for ExternalDriverFactory {
    fn name(&self) -> &str {
        self.lib.name()
    }
    fn description(&self) -> &str {
        self.lib.description()
    }
    fn params(&self) -> &[ParamSpec] {
        self.params
    }
    fn create(&self, params: &Params, context: &DriverContext) -> Result<Box<dyn RobotDriver>, PluginError> {
        let vals = values(self.params, params)?;
        let t = context.hole.translation.vector;
        let ctx = tacdiff_abi::DriverContext {
            hole_position_m: [t.x, t.y, t.z],
            hole_orientation: quaternion(&context.hole.rotation),
            seed: context.seed,
        };
        let vt = self.vt();
        let mut instance: *mut c_void = std::ptr::null_mut();
        // SAFETY: `vals.len()` readable values, a readable context and a writable out-pointer.
        let status = unsafe { (vt.create)(vals.as_ptr(), vals.len(), &ctx, &mut instance) };
        if status != STATUS_OK || instance.is_null() {
            return Err(match status_error(status, read_error(vt.last_error, std::ptr::null_mut())) {
                PluginError::Failed { context: m, source: None } => PluginError::Params(m),
                e => e,
            });
        }
        // From here on `driver` owns the instance and destroys it on every path.
        let mut driver = ExternalDriver {
            lib: self.lib.clone(),
            instance,
            info: DriverInfo {
                name: self.lib.name().to_string(),
                period_s: 0.0,
                torque_limit: JointVector::zeros(),
                torque_rate_limit: 0.0,
                adds_gravity: false,
                simulated: true,
                command_delay_ticks: 0,
            },
            state: DriverState::default(),
        };
        let mut info = tacdiff_abi::DriverInfo::default();
        // SAFETY: a live instance and a writable info.
        let status = unsafe { (vt.info)(instance, &mut info) };
        if status != STATUS_OK {
            return Err(status_error(status, read_error(vt.last_error, instance)));
        }
        let limits_ok = info.torque_limit.iter().all(|l| l.is_finite() && *l >= 0.0);
        if !(info.period_s.is_finite() && info.period_s > 0.0 && info.period_s <= 1.0) {
            return Err(PluginError::failed(format!(
                "its info gives the control period {} s; expected a period in (0, 1] s",
                info.period_s
            )));
        }
        if !(limits_ok && info.torque_rate_limit.is_finite() && info.torque_rate_limit > 0.0) {
            return Err(PluginError::failed(format!(
                "its info gives torque limits {:?} Nm and a rate limit of {} Nm/s; expected finite, \
                 non-negative limits and a positive rate",
                info.torque_limit, info.torque_rate_limit
            )));
        }
        driver.info.period_s = info.period_s;
        driver.info.torque_limit = JointVector::from_column_slice(&info.torque_limit);
        driver.info.torque_rate_limit = info.torque_rate_limit;
        driver.info.adds_gravity = info.adds_gravity != 0;
        driver.info.simulated = info.simulated != 0;
        driver.info.command_delay_ticks = info.command_delay_ticks;
        Ok(Box::new(driver))
    }
}

struct ExternalDriver {
    lib: ExternalLibrary,
    instance: *mut c_void,
    info: DriverInfo,
    /// What `read` fills across the boundary, reused every tick.
    state: DriverState,
}

// SAFETY: an instance is used by one thread at a time (the executor's), as the ABI requires.
unsafe impl Send for ExternalDriver {}

impl ExternalDriver {
    fn vt(&self) -> &DriverVTable {
        // SAFETY: created from a DRIVER library.
        unsafe { &*self.lib.vtable_ptr().cast::<DriverVTable>() }
    }

    /// The plugin's error text; only ever called on a failed call, so its allocation is off the
    /// steady path.
    fn error(&self, status: i32) -> String {
        status_error(status, read_error(self.vt().last_error, self.instance)).to_string()
    }
}

impl RobotDriver for ExternalDriver {
    fn info(&self) -> &DriverInfo {
        &self.info
    }

    fn start_trial(&mut self, seed: u64) -> Result<crate::driver::TrialSetup, DriverError> {
        let mut setup = tacdiff_abi::TrialSetup::default();
        // SAFETY: a live instance and a writable setup.
        let status = unsafe { (self.vt().start_trial)(self.instance, seed, &mut setup) };
        if status != STATUS_OK {
            return Err(DriverError::Setup(self.error(status)));
        }
        let true_hole = (setup.has_true_hole != 0)
            .then(|| pose(&setup.true_hole_position_m, &setup.true_hole_orientation));
        Ok(TrialSetup { true_hole })
    }

    fn read(&mut self, state: &mut RobotState, model: &mut RobotModel) -> Result<(), DriverError> {
        // SAFETY: a live instance and the adapter's own state buffer.
        let status = unsafe { (self.vt().read)(self.instance, &mut self.state) };
        if status != STATUS_OK {
            return Err(DriverError::Fault(self.error(status)));
        }
        let s = &self.state;
        state.time_s = s.time_s;
        state.q = JointVector::from_column_slice(&s.q);
        state.dq = JointVector::from_column_slice(&s.dq);
        state.tau_measured = JointVector::from_column_slice(&s.tau_measured);
        state.pose = pose(&s.position_m, &s.orientation);
        state.twist = Twist::from_column_slice(&s.twist);
        state.external_wrench = Wrench::from_column_slice(&s.external_wrench);
        model.mass = JointMatrix::from_row_slice(&s.mass);
        model.coriolis = JointVector::from_column_slice(&s.coriolis);
        model.gravity = JointVector::from_column_slice(&s.gravity);
        model.jacobian = Jacobian::from_row_slice(&s.jacobian);
        model.body_jacobian = Jacobian::from_row_slice(&s.body_jacobian);
        Ok(())
    }

    fn write(&mut self, tau: &JointVector) -> Result<(), DriverError> {
        // SAFETY: 7 contiguous readable values.
        let status = unsafe { (self.vt().write)(self.instance, tau.as_ptr()) };
        if status != STATUS_OK {
            return Err(DriverError::Fault(self.error(status)));
        }
        Ok(())
    }

    fn finish_trial(&mut self) {
        // SAFETY: a live instance.
        let status = unsafe { (self.vt().finish_trial)(self.instance) };
        if status != STATUS_OK {
            tracing::warn!("driver {} failed to finish the trial: {}", self.info.name, self.error(status));
        }
    }
}

impl Drop for ExternalDriver {
    fn drop(&mut self) {
        // SAFETY: created by this library's `create`, destroyed once.
        unsafe { (self.vt().destroy)(self.instance) };
    }
}
