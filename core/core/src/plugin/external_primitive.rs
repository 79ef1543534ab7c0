//! External primitives: a [`Primitive`] over a library's [`PrimitiveVTable`]. The tick's input
//! and command cross the boundary in fixed-size structs the adapter owns, so a tick allocates
//! nothing.

use super::external::{read_error, status_error};
use super::external_params::{declared, values};
use super::external_pose::{pose, quaternion};
use crate::command::{Command, FeedForward};
use crate::nalgebra::{Matrix6, Vector6};
use crate::params::{ParamSpec, Params};
use crate::plugin::{ExternalLibrary, PluginError};
use crate::primitive::{Primitive, PrimitiveFactory, Status, TickContext};
use crate::spatial::Wrench;
use std::ffi::c_void;
use tacdiff_abi::primitive::{FEED_FORWARD_POLICY, FEED_FORWARD_WRENCH};
use tacdiff_abi::{PrimitiveCommand, PrimitiveInput, PrimitiveStatus, PrimitiveVTable, STATUS_OK};

/// A primitive library, registered under its name.
pub struct ExternalPrimitiveFactory {
    lib: ExternalLibrary,
    params: &'static [ParamSpec],
    runs_policy: bool,
}

impl ExternalPrimitiveFactory {
    /// Reads the parameter table of a loaded primitive library.
    pub fn new(lib: ExternalLibrary, path: &std::path::Path) -> Result<Self, PluginError> {
        // SAFETY: checked kind PRIMITIVE at load, so the vtable is a PrimitiveVTable.
        let vt = unsafe { &*lib.vtable_ptr().cast::<PrimitiveVTable>() };
        let params = declared(vt.params, vt.param_count)
            .map_err(|reason| PluginError::Load { path: path.display().to_string(), reason })?;
        let runs_policy = vt.runs_policy != 0;
        Ok(Self { lib, params, runs_policy })
    }
}

impl PrimitiveFactory for ExternalPrimitiveFactory {
    fn name(&self) -> &str {
        self.lib.name()
    }
    fn description(&self) -> &str {
        self.lib.description()
    }
    fn params(&self) -> &[ParamSpec] {
        self.params
    }
    fn runs_policy(&self) -> bool {
        self.runs_policy
    }
    fn create(&self, params: &Params) -> Result<Box<dyn Primitive>, PluginError> {
        let vals = values(self.params, params)?;
        // SAFETY: as in `new`.
        let vt = unsafe { &*self.lib.vtable_ptr().cast::<PrimitiveVTable>() };
        let mut instance: *mut c_void = std::ptr::null_mut();
        // SAFETY: `vals.len()` readable values and a writable out-pointer.
        let status = unsafe { (vt.create)(vals.as_ptr(), vals.len(), &mut instance) };
        if status != STATUS_OK || instance.is_null() {
            return Err(match status_error(status, read_error(vt.last_error, std::ptr::null_mut())) {
                PluginError::Failed { context: m, source: None } => PluginError::Params(m),
                e => e,
            });
        }
        Ok(Box::new(ExternalPrimitive {
            lib: self.lib.clone(),
            instance,
            input: PrimitiveInput::default(),
            command: PrimitiveCommand::default(),
        }))
    }
}

struct ExternalPrimitive {
    lib: ExternalLibrary,
    instance: *mut c_void,
    /// Reused every tick.
    input: PrimitiveInput,
    /// Reused every tick.
    command: PrimitiveCommand,
}

// SAFETY: an instance is used by one thread at a time (the executor's), as the ABI requires.
unsafe impl Send for ExternalPrimitive {}

fn fill_input(input: &mut PrimitiveInput, ctx: &TickContext<'_>) {
    let p = ctx.state.pose.translation.vector;
    let h = ctx.hole.translation.vector;
    input.time_s = ctx.time_s;
    input.dt_s = ctx.dt_s;
    input.position_m = [p.x, p.y, p.z];
    input.orientation = quaternion(&ctx.state.pose.rotation);
    input.twist.copy_from_slice(ctx.state.twist.as_slice());
    input.observation = ctx.observation.0;
    input.hole_position_m = [h.x, h.y, h.z];
    input.hole_orientation = quaternion(&ctx.hole.rotation);
    input.depth_m = ctx.depth_m;
}

fn to_abi(cmd: &Command, out: &mut PrimitiveCommand) {
    let p = cmd.pose.translation.vector;
    out.position_m = [p.x, p.y, p.z];
    out.orientation = quaternion(&cmd.pose.rotation);
    out.twist.copy_from_slice(cmd.twist.as_slice());
    out.acceleration.copy_from_slice(cmd.acceleration.as_slice());
    for r in 0..6 {
        for c in 0..6 {
            out.stiffness[r * 6 + c] = cmd.stiffness[(r, c)];
            out.damping[r * 6 + c] = cmd.damping[(r, c)];
        }
    }
    match cmd.feed_forward {
        FeedForward::Wrench(w) => {
            out.feed_forward = FEED_FORWARD_WRENCH;
            out.wrench.copy_from_slice(w.as_slice());
        }
        FeedForward::Policy => {
            out.feed_forward = FEED_FORWARD_POLICY;
            out.wrench = [0.0; 6];
        }
    }
}

fn from_abi(c: &PrimitiveCommand, cmd: &mut Command) -> Result<(), PluginError> {
    cmd.feed_forward = match c.feed_forward {
        FEED_FORWARD_WRENCH => FeedForward::Wrench(Wrench::from_column_slice(&c.wrench)),
        FEED_FORWARD_POLICY => FeedForward::Policy,
        other => {
            return Err(PluginError::failed(format!("its command has the unknown feed_forward {other}")));
        }
    };
    cmd.pose = pose(&c.position_m, &c.orientation);
    cmd.twist = Vector6::from_column_slice(&c.twist);
    cmd.acceleration = Vector6::from_column_slice(&c.acceleration);
    cmd.stiffness = Matrix6::from_row_slice(&c.stiffness);
    cmd.damping = Matrix6::from_row_slice(&c.damping);
    Ok(())
}

impl ExternalPrimitive {
    fn vt(&self) -> &PrimitiveVTable {
        // SAFETY: created from a PRIMITIVE library.
        unsafe { &*self.lib.vtable_ptr().cast::<PrimitiveVTable>() }
    }

    /// The plugin's error; only built on a failed call, off the steady path.
    fn error(&self, status: i32) -> PluginError {
        status_error(status, read_error(self.vt().last_error, self.instance))
    }
}

impl Primitive for ExternalPrimitive {
    fn start(&mut self, ctx: &TickContext<'_>) -> Result<(), PluginError> {
        fill_input(&mut self.input, ctx);
        // SAFETY: a live instance and the adapter's own input.
        let status = unsafe { (self.vt().start)(self.instance, &self.input) };
        if status != STATUS_OK {
            return Err(self.error(status));
        }
        Ok(())
    }

    fn tick(&mut self, ctx: &TickContext<'_>, command: &mut Command) -> Result<Status, PluginError> {
        fill_input(&mut self.input, ctx);
        to_abi(command, &mut self.command);
        let mut status_out = u32::MAX;
        // SAFETY: a live instance, the adapter's own input and command, a writable status.
        let status =
            unsafe { (self.vt().tick)(self.instance, &self.input, &mut self.command, &mut status_out) };
        if status != STATUS_OK {
            return Err(self.error(status));
        }
        from_abi(&self.command, command)?;
        match status_out {
            s if s == PrimitiveStatus::Running as u32 => Ok(Status::Running),
            s if s == PrimitiveStatus::Success as u32 => Ok(Status::Success),
            s if s == PrimitiveStatus::Failure as u32 => Ok(Status::Failure),
            other => Err(PluginError::failed(format!("its tick returned the unknown status {other}"))),
        }
    }

    fn halt(&mut self) {
        // SAFETY: a live instance. A failed halt changes nothing: the executor holds a safe
        // command after a halt either way.
        let _ = unsafe { (self.vt().halt)(self.instance) };
    }
}

impl Drop for ExternalPrimitive {
    fn drop(&mut self) {
        // SAFETY: created by this library's `create`, destroyed once.
        unsafe { (self.vt().destroy)(self.instance) };
    }
}
