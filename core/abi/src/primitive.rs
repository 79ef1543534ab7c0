//! The primitive kind ([`crate::kind::PRIMITIVE`]): a tree leaf that writes the impedance
//! set-point each tick. Its input and command are fixed-size `#[repr(C)]` structs the host owns,
//! so a tick crosses the boundary without allocating.

use crate::decl::ParamDecl;
use std::ffi::c_void;

/// Length of the observation (external wrench, internal wrench, TCP twist).
pub const OBSERVATION_LEN: usize = 18;

/// Everything a primitive may read during a tick.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PrimitiveInput {
    /// Trial time [s].
    pub time_s: f64,
    /// Control period [s].
    pub dt_s: f64,
    /// Measured TCP position in the base frame [m].
    pub position_m: [f64; 3],
    /// Measured TCP orientation, unit quaternion (w, x, y, z).
    pub orientation: [f64; 4],
    /// Measured TCP twist in the base frame [m/s, rad/s].
    pub twist: [f64; 6],
    /// The observation: f_ext xyz [N], tau_ext xyz [Nm] (TCP frame), f_in, tau_in (TCP frame),
    /// v [m/s], omega [rad/s] (base frame).
    pub observation: [f64; OBSERVATION_LEN],
    /// The task's nominal hole position in the base frame [m].
    pub hole_position_m: [f64; 3],
    /// The nominal hole orientation (w, x, y, z); its z axis points into the hole.
    pub hole_orientation: [f64; 4],
    /// Insertion depth of the TCP along the nominal hole's z axis [m] (positive inside).
    pub depth_m: f64,
}

/// `feed_forward` value: apply [`PrimitiveCommand::wrench`] as is.
pub const FEED_FORWARD_WRENCH: u32 = 0;
/// `feed_forward` value: the task's policy, through its filter.
pub const FEED_FORWARD_POLICY: u32 = 1;

/// The impedance controller's inputs for one tick. On entry to `tick` it holds the previous
/// tick's command. Matrices are 6 x 6 row-major, in the frame of the desired pose.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrimitiveCommand {
    /// Desired TCP position in the base frame [m].
    pub position_m: [f64; 3],
    /// Desired TCP orientation (w, x, y, z).
    pub orientation: [f64; 4],
    /// Desired twist in the base frame [m/s, rad/s].
    pub twist: [f64; 6],
    /// Desired acceleration in the base frame [m/s^2, rad/s^2].
    pub acceleration: [f64; 6],
    /// Stiffness K [N/m, Nm/rad].
    pub stiffness: [f64; 36],
    /// Damping D [N s/m, Nm s/rad].
    pub damping: [f64; 36],
    /// [`FEED_FORWARD_WRENCH`] or [`FEED_FORWARD_POLICY`].
    pub feed_forward: u32,
    /// Feed-forward wrench in the TCP frame [N, Nm], used with [`FEED_FORWARD_WRENCH`].
    pub wrench: [f64; 6],
}

impl Default for PrimitiveCommand {
    fn default() -> Self {
        Self {
            position_m: [0.0; 3],
            orientation: [1.0, 0.0, 0.0, 0.0],
            twist: [0.0; 6],
            acceleration: [0.0; 6],
            stiffness: [0.0; 36],
            damping: [0.0; 36],
            feed_forward: FEED_FORWARD_WRENCH,
            wrench: [0.0; 6],
        }
    }
}

/// Result of a tick, as written to `tick`'s `status` out-parameter.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PrimitiveStatus {
    /// Not done yet.
    Running = 0,
    /// Goal reached.
    Success = 1,
    /// Done, goal not reached.
    Failure = 2,
}

/// Functions of a primitive plugin.
#[repr(C)]
pub struct PrimitiveVTable {
    /// The declared parameters, `param_count` of them.
    pub params: *const ParamDecl,
    /// Number of declared parameters.
    pub param_count: usize,
    /// 1 when the primitive's command can ask for the task's policy ([`FEED_FORWARD_POLICY`]).
    pub runs_policy: u32,
    /// Creates an instance from `count` parameter values (declaration order).
    pub create: unsafe extern "C" fn(values: *const f64, count: usize, out: *mut *mut c_void) -> i32,
    /// The leaf became active.
    pub start: unsafe extern "C" fn(instance: *mut c_void, input: *const PrimitiveInput) -> i32,
    /// One tick: updates `command` and writes a [`PrimitiveStatus`] to `status`. Must not
    /// allocate.
    pub tick: unsafe extern "C" fn(
        instance: *mut c_void,
        input: *const PrimitiveInput,
        command: *mut PrimitiveCommand,
        status: *mut u32,
    ) -> i32,
    /// The leaf was abandoned by its parent while running.
    pub halt: unsafe extern "C" fn(instance: *mut c_void) -> i32,
    /// Frees an instance.
    pub destroy: unsafe extern "C" fn(instance: *mut c_void),
    /// As [`crate::FilterVTable::last_error`].
    pub last_error: unsafe extern "C" fn(instance: *mut c_void, buf: *mut u8, cap: usize) -> usize,
}

// SAFETY: only function pointers and a pointer to the plugin's immutable static declarations.
unsafe impl Sync for PrimitiveVTable {}

/// The Rust side of a primitive plugin, for use with [`crate::export_primitive!`].
pub trait ExportPrimitive: Sized + 'static {
    /// The parameters the host validates and passes to [`ExportPrimitive::create`].
    const PARAMS: &'static [ParamDecl];
    /// Whether the command can ask for the task's policy.
    const RUNS_POLICY: bool = false;
    /// Builds one instance from its parameter values (declaration order, within bounds).
    fn create(params: &[f64]) -> Result<Self, String>;
    /// The leaf became active (latch the start pose here).
    fn start(&mut self, input: &PrimitiveInput) -> Result<(), String>;
    /// One tick. Must not allocate (an `Err` may).
    fn tick(
        &mut self,
        input: &PrimitiveInput,
        command: &mut PrimitiveCommand,
    ) -> Result<PrimitiveStatus, String>;
    /// The leaf was abandoned while running.
    fn halt(&mut self) {}
}

mod glue {
    use super::{ExportPrimitive, PrimitiveCommand, PrimitiveInput, PrimitiveVTable};
    use crate::export::{destroy, last_error, with_instance};
    use std::ffi::c_void;

    unsafe extern "C" fn create<T: ExportPrimitive>(
        values: *const f64,
        count: usize,
        out: *mut *mut c_void,
    ) -> i32 {
        let values = if count == 0 {
            &[][..]
        } else {
            // SAFETY: the host passes `count` readable values.
            unsafe { std::slice::from_raw_parts(values, count) }
        };
        // SAFETY: `out` is writable by contract.
        unsafe { crate::export::emplace(out, || T::create(values)) }
    }

    unsafe extern "C" fn start<T: ExportPrimitive>(
        instance: *mut c_void,
        input: *const PrimitiveInput,
    ) -> i32 {
        // SAFETY: the host passes a readable input.
        let input = unsafe { &*input };
        // SAFETY: a live instance.
        unsafe { with_instance::<T>(instance, |p| p.start(input)) }
    }

    unsafe extern "C" fn tick<T: ExportPrimitive>(
        instance: *mut c_void,
        input: *const PrimitiveInput,
        command: *mut PrimitiveCommand,
        status: *mut u32,
    ) -> i32 {
        // SAFETY: the host passes a readable input and a writable command and status it owns.
        let (input, command, status) = unsafe { (&*input, &mut *command, &mut *status) };
        // SAFETY: a live instance.
        unsafe {
            with_instance::<T>(instance, |p| {
                *status = p.tick(input, command)? as u32;
                Ok(())
            })
        }
    }

    unsafe extern "C" fn halt<T: ExportPrimitive>(instance: *mut c_void) -> i32 {
        // SAFETY: a live instance.
        unsafe {
            with_instance::<T>(instance, |p| {
                p.halt();
                Ok(())
            })
        }
    }

    /// The vtable for primitive type `T`.
    pub const fn primitive_vtable<T: ExportPrimitive>() -> PrimitiveVTable {
        PrimitiveVTable {
            params: T::PARAMS.as_ptr(),
            param_count: T::PARAMS.len(),
            runs_policy: T::RUNS_POLICY as u32,
            create: create::<T>,
            start: start::<T>,
            tick: tick::<T>,
            halt: halt::<T>,
            destroy: destroy::<T>,
            last_error: last_error::<T>,
        }
    }
}

#[doc(hidden)]
pub use glue::primitive_vtable;

/// Exports `$ty` (an [`ExportPrimitive`]) as this library's plugin. Arguments as
/// [`crate::export_driver!`].
#[macro_export]
macro_rules! export_primitive {
    ($ty:ty, $name:literal, $desc:literal) => {
        $crate::export_primitive!($ty, $name, $desc, $crate::API_VERSION);
    };
    ($ty:ty, $name:literal, $desc:literal, $version:expr) => {
        static __TACDIFF_VTABLE: $crate::PrimitiveVTable = $crate::primitive::primitive_vtable::<$ty>();
        $crate::__descriptor!($crate::kind::PRIMITIVE, $name, $desc, $version);
    };
}
