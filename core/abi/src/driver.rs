//! The driver kind ([`crate::kind::DRIVER`]): a robot or simulator the host's executor reads
//! and commands every control period. Every per-tick value is a fixed-size `#[repr(C)]`
//! struct the host owns, so a tick crosses the boundary without allocating.

use crate::decl::ParamDecl;
use std::ffi::c_void;

/// Joints of the arms tacdiff drives; torque and joint vectors have this length.
pub const JOINTS: usize = 7;

/// Task facts a driver gets at creation.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DriverContext {
    /// Nominal hole position in the base frame [m].
    pub hole_position_m: [f64; 3],
    /// Nominal hole orientation in the base frame, unit quaternion (w, x, y, z). The hole's z
    /// axis points into the hole.
    pub hole_orientation: [f64; 4],
    /// Base seed of the run.
    pub seed: u64,
}

/// Static facts about the robot, read once after `create`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DriverInfo {
    /// Control period [s] (0.001 for a 1 kHz loop).
    pub period_s: f64,
    /// Per-joint torque limit [Nm]; the host clamps commands to it.
    pub torque_limit: [f64; JOINTS],
    /// Torque rate limit [Nm/s].
    pub torque_rate_limit: f64,
    /// Ticks between the state a command answers and the tick it is applied (0 in a simulator
    /// that applies `write`'s torque to the state `read` returned).
    pub command_delay_ticks: u32,
    /// 1 when the robot compensates gravity itself (the host then leaves g(q) out), else 0.
    pub adds_gravity: u8,
    /// 1 when `write` advances simulated time (virtual clock), 0 when `read` waits for the
    /// robot's real-time tick.
    pub simulated: u8,
}

/// What a trial starts from.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TrialSetup {
    /// 1 when the driver knows the hole's true pose (a simulator does), else 0.
    pub has_true_hole: u8,
    /// The true hole position in the base frame [m].
    pub true_hole_position_m: [f64; 3],
    /// The true hole orientation, unit quaternion (w, x, y, z).
    pub true_hole_orientation: [f64; 4],
}

/// The robot's state and dynamic model at one tick, written by `read`. Matrices are row-major:
/// `mass[i * 7 + j]` is M(q)_ij, `jacobian[r * 7 + j]` is J_rj.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriverState {
    /// Time since the start of the trial [s].
    pub time_s: f64,
    /// Joint positions [rad, or m for a prismatic joint].
    pub q: [f64; JOINTS],
    /// Joint velocities.
    pub dq: [f64; JOINTS],
    /// Measured joint torques [Nm or N], including gravity compensation when the robot adds it.
    pub tau_measured: [f64; JOINTS],
    /// TCP position in the base frame [m].
    pub position_m: [f64; 3],
    /// TCP orientation in the base frame, unit quaternion (w, x, y, z).
    pub orientation: [f64; 4],
    /// TCP twist in the base frame [m/s, rad/s].
    pub twist: [f64; 6],
    /// External wrench on the TCP in the TCP frame [N, Nm] (a wrist sensor's reading).
    pub external_wrench: [f64; 6],
    /// Joint-space mass matrix M(q), row-major.
    pub mass: [f64; JOINTS * JOINTS],
    /// Coriolis and centrifugal torques C(q, dq) dq.
    pub coriolis: [f64; JOINTS],
    /// Gravity torques g(q).
    pub gravity: [f64; JOINTS],
    /// Base-frame Jacobian of the TCP, 6 x 7 row-major.
    pub jacobian: [f64; 6 * JOINTS],
    /// Body (TCP-frame) Jacobian, 6 x 7 row-major.
    pub body_jacobian: [f64; 6 * JOINTS],
}

impl Default for DriverState {
    fn default() -> Self {
        let mut mass = [0.0; JOINTS * JOINTS];
        for i in 0..JOINTS {
            mass[i * JOINTS + i] = 1.0;
        }
        Self {
            time_s: 0.0,
            q: [0.0; JOINTS],
            dq: [0.0; JOINTS],
            tau_measured: [0.0; JOINTS],
            position_m: [0.0; 3],
            orientation: [1.0, 0.0, 0.0, 0.0],
            twist: [0.0; 6],
            external_wrench: [0.0; 6],
            mass,
            coriolis: [0.0; JOINTS],
            gravity: [0.0; JOINTS],
            jacobian: [0.0; 6 * JOINTS],
            body_jacobian: [0.0; 6 * JOINTS],
        }
    }
}

/// Functions of a driver plugin. Per trial the host calls `start_trial`, then per tick `read`
/// and `write`, then `finish_trial`. A non-OK status from `read` or `write` ends the trial as a
/// driver fault, with the text of `last_error(instance)`.
#[repr(C)]
pub struct DriverVTable {
    /// The declared parameters, `param_count` of them.
    pub params: *const ParamDecl,
    /// Number of declared parameters.
    pub param_count: usize,
    /// Creates an instance from `count` parameter values (declaration order) and the task's
    /// context. On failure the message is available from `last_error(null)`.
    pub create: unsafe extern "C" fn(
        values: *const f64,
        count: usize,
        context: *const DriverContext,
        out: *mut *mut c_void,
    ) -> i32,
    /// Writes the robot's static facts.
    pub info: unsafe extern "C" fn(instance: *mut c_void, out: *mut DriverInfo) -> i32,
    /// Puts the robot (or the world, perturbed from `seed`) in its start state.
    pub start_trial: unsafe extern "C" fn(instance: *mut c_void, seed: u64, out: *mut TrialSetup) -> i32,
    /// Writes the current state and model. Must not allocate.
    pub read: unsafe extern "C" fn(instance: *mut c_void, out: *mut DriverState) -> i32,
    /// Applies 7 joint torques (clamped by the host) until the next tick. Must not allocate.
    pub write: unsafe extern "C" fn(instance: *mut c_void, tau: *const f64) -> i32,
    /// Ends the trial.
    pub finish_trial: unsafe extern "C" fn(instance: *mut c_void) -> i32,
    /// Frees an instance.
    pub destroy: unsafe extern "C" fn(instance: *mut c_void),
    /// As [`crate::FilterVTable::last_error`].
    pub last_error: unsafe extern "C" fn(instance: *mut c_void, buf: *mut u8, cap: usize) -> usize,
}

// SAFETY: only function pointers and a pointer to the plugin's immutable static declarations.
unsafe impl Sync for DriverVTable {}

/// The Rust side of a driver plugin, for use with [`crate::export_driver!`].
pub trait ExportDriver: Sized + 'static {
    /// The parameters the host validates and passes to [`ExportDriver::create`].
    const PARAMS: &'static [ParamDecl];
    /// Builds the driver from its parameter values (declaration order, within bounds).
    fn create(params: &[f64], context: &DriverContext) -> Result<Self, String>;
    /// The robot's static facts.
    fn info(&self) -> DriverInfo;
    /// Start state of a trial, perturbed from `seed`.
    fn start_trial(&mut self, seed: u64) -> Result<TrialSetup, String>;
    /// The state now. Called every tick: must not allocate (an `Err` may).
    fn read(&mut self, state: &mut DriverState) -> Result<(), String>;
    /// Applies torques for one period. Called every tick: must not allocate (an `Err` may).
    fn write(&mut self, tau: &[f64; JOINTS]) -> Result<(), String>;
    /// Ends the trial.
    fn finish_trial(&mut self) {}
}

mod glue {
    use super::{DriverContext, DriverInfo, DriverState, DriverVTable, ExportDriver, JOINTS, TrialSetup};
    use crate::export::{destroy, last_error, with_instance};
    use std::ffi::c_void;

    unsafe extern "C" fn create<T: ExportDriver>(
        values: *const f64,
        count: usize,
        context: *const DriverContext,
        out: *mut *mut c_void,
    ) -> i32 {
        let values = if count == 0 {
            &[][..]
        } else {
            // SAFETY: the host passes `count` readable values.
            unsafe { std::slice::from_raw_parts(values, count) }
        };
        // SAFETY: the host passes a readable context.
        let context = unsafe { &*context };
        // SAFETY: `out` is writable by contract.
        unsafe { crate::export::emplace(out, || T::create(values, context)) }
    }

    unsafe extern "C" fn info<T: ExportDriver>(instance: *mut c_void, out: *mut DriverInfo) -> i32 {
        // SAFETY: a live instance and a writable `out`, by the host's contract.
        unsafe {
            with_instance::<T>(instance, |d| {
                *out = d.info();
                Ok(())
            })
        }
    }

    unsafe extern "C" fn start_trial<T: ExportDriver>(
        instance: *mut c_void,
        seed: u64,
        out: *mut TrialSetup,
    ) -> i32 {
        // SAFETY: as `info`.
        unsafe {
            with_instance::<T>(instance, |d| {
                *out = d.start_trial(seed)?;
                Ok(())
            })
        }
    }

    unsafe extern "C" fn read<T: ExportDriver>(instance: *mut c_void, out: *mut DriverState) -> i32 {
        // SAFETY: the host passes a writable state it owns.
        let state = unsafe { &mut *out };
        // SAFETY: a live instance.
        unsafe { with_instance::<T>(instance, |d| d.read(state)) }
    }

    unsafe extern "C" fn write<T: ExportDriver>(instance: *mut c_void, tau: *const f64) -> i32 {
        // SAFETY: the host passes 7 readable values.
        let tau = unsafe { &*tau.cast::<[f64; JOINTS]>() };
        // SAFETY: a live instance.
        unsafe { with_instance::<T>(instance, |d| d.write(tau)) }
    }

    unsafe extern "C" fn finish_trial<T: ExportDriver>(instance: *mut c_void) -> i32 {
        // SAFETY: a live instance.
        unsafe {
            with_instance::<T>(instance, |d| {
                d.finish_trial();
                Ok(())
            })
        }
    }

    /// The vtable for driver type `T`.
    pub const fn driver_vtable<T: ExportDriver>() -> DriverVTable {
        DriverVTable {
            params: T::PARAMS.as_ptr(),
            param_count: T::PARAMS.len(),
            create: create::<T>,
            info: info::<T>,
            start_trial: start_trial::<T>,
            read: read::<T>,
            write: write::<T>,
            finish_trial: finish_trial::<T>,
            destroy: destroy::<T>,
            last_error: last_error::<T>,
        }
    }
}

#[doc(hidden)]
pub use glue::driver_vtable;

/// Exports `$ty` (an [`ExportDriver`]) as this library's plugin.
///
/// `export_driver!(MyDriver, "name", "description");` An optional fourth argument overrides the
/// API version written into the descriptor (only useful to test the host's refusal).
#[macro_export]
macro_rules! export_driver {
    ($ty:ty, $name:literal, $desc:literal) => {
        $crate::export_driver!($ty, $name, $desc, $crate::API_VERSION);
    };
    ($ty:ty, $name:literal, $desc:literal, $version:expr) => {
        static __TACDIFF_VTABLE: $crate::DriverVTable = $crate::driver::driver_vtable::<$ty>();
        $crate::__descriptor!($crate::kind::DRIVER, $name, $desc, $version);
    };
}
