//! A primitive written in Rhai.
//!
//! The script defines `fn tick(p)` (and optionally `fn start(p)`), where `p` is an object map of
//! the node's parameters plus `elapsed` (seconds since the primitive started). `tick` returns a map
//! with any of:
//!
//! - `status`: `"running"` (default), `"success"` or `"failure"`;
//! - `wrench`: six numbers, the feed-forward wrench in the TCP frame [N, Nm];
//! - `offset`: three or six numbers, the set-point relative to the pose at start, in the nominal
//!   hole frame: translation [m] then rotation vector [rad];
//! - `stiffness`: six numbers [N/m x3, Nm/rad x3]; `damping_ratio`: a number.
//!
//! Script primitives allocate (Rhai maps and arrays) on every tick: they are for prototyping a
//! skill; a compiled primitive is the real-time version of the same idea.

use super::{Primitive, Status, TickContext};
use crate::command::{Command, FeedForward};
use crate::error::PluginError;
use crate::script::{ScriptEngine, ScriptError, ScriptOrigin};
use crate::spatial::{Pose, damping_for, diagonal6};
use nalgebra::{Translation3, UnitQuaternion, Vector3};
use rhai::{AST, Dynamic, FnAccess, Map, Scope};
use std::path::Path;

/// What a script primitive is built from.
pub struct ScriptPrimitiveSpec<'a> {
    /// The script file.
    pub file: &'a Path,
    /// Its parameters.
    pub params: Map,
}

/// A running script primitive.
pub struct ScriptPrimitive {
    engine: ScriptEngine,
    ast: AST,
    origin: ScriptOrigin,
    params: Map,
    has_start: bool,
    /// Lines of `fn start` and `fn tick`, for errors Rhai reports without a position (the
    /// operation limit is reported at the call from Rust).
    fn_lines: [usize; 2],
    started_s: f64,
    start_pose: Pose,
}

impl ScriptPrimitive {
    /// Reads and compiles the script; checks that it defines `tick`.
    pub fn load(engine: &ScriptEngine, spec: ScriptPrimitiveSpec<'_>) -> Result<Self, ScriptError> {
        let origin = ScriptOrigin::file(spec.file);
        let text = crate::files::read_text(spec.file)
            .map_err(|e| origin.error(rhai::Position::NONE, format!("cannot read script: {e}")))?;
        let ast = engine.engine().compile(&text).map_err(|e| origin.error(e.position(), e.0.to_string()))?;
        let has = |name: &str| {
            ast.iter_functions()
                .any(|f| f.name == name && f.params.len() == 1 && f.access != FnAccess::Private)
        };
        if !has("tick") {
            return Err(origin.error(rhai::Position::NONE, "script defines no `fn tick(p)`"));
        }
        let line_of = |name: &str| {
            text.lines().position(|l| l.trim_start().starts_with(&format!("fn {name}("))).map_or(1, |i| i + 1)
        };
        Ok(Self {
            engine: engine.clone(),
            fn_lines: [line_of("start"), line_of("tick")],
            has_start: has("start"),
            ast,
            origin,
            params: spec.params,
            started_s: 0.0,
            start_pose: Pose::identity(),
        })
    }

    fn call(&self, name: &str, elapsed: f64) -> Result<Dynamic, ScriptError> {
        let mut p = self.params.clone();
        p.insert("elapsed".into(), Dynamic::from_float(elapsed));
        let mut scope = Scope::new();
        self.engine.engine().call_fn::<Dynamic>(&mut scope, &self.ast, name, (p,)).map_err(|e| {
            let mut err = self.origin.eval_error(&e);
            if !err.message.starts_with("in fn ") {
                err.message = format!("in fn {name}: {}", err.message);
            }
            if e.position().is_none() && err.line == 1 && err.col == 1 {
                err.line = self.fn_lines[usize::from(name == "tick")];
            }
            if matches!(*e, rhai::EvalAltResult::ErrorTooManyOperations(_)) {
                err.message = format!(
                    "{} (the limit is {} per call: a runaway loop?)",
                    err.message,
                    self.engine.engine().max_operations()
                );
            }
            err
        })
    }

    fn numbers(&self, v: &Dynamic, key: &str, lens: &[usize]) -> Result<Vec<f64>, ScriptError> {
        let bad =
            || self.origin.error(rhai::Position::NONE, format!("`{key}` must be a list of {lens:?} numbers"));
        let arr = v.clone().into_array().map_err(|_| bad())?;
        if !lens.contains(&arr.len()) {
            return Err(bad());
        }
        let mut out = Vec::with_capacity(arr.len());
        for x in &arr {
            let f = x.as_float().or_else(|_| x.as_int().map(|i| i as f64)).map_err(|_| bad())?;
            if !f.is_finite() {
                return Err(bad());
            }
            out.push(f);
        }
        Ok(out)
    }

    fn apply(&self, out: Dynamic, ctx: &TickContext<'_>, cmd: &mut Command) -> Result<Status, ScriptError> {
        let Some(map) = out.try_cast::<Map>() else {
            return Err(self.origin.error(rhai::Position::NONE, "`tick` must return an object map"));
        };
        let mut status = Status::Running;
        for (k, v) in &map {
            match k.as_str() {
                "status" => {
                    status = match v.clone().into_string().as_deref() {
                        Ok("running") => Status::Running,
                        Ok("success") => Status::Success,
                        Ok("failure") => Status::Failure,
                        _ => {
                            return Err(self.origin.error(
                                rhai::Position::NONE,
                                "`status` must be \"running\", \"success\" or \"failure\"",
                            ));
                        }
                    }
                }
                "wrench" => {
                    let w = self.numbers(v, k, &[6])?;
                    cmd.feed_forward = FeedForward::Wrench(nalgebra::Vector6::from_column_slice(&w));
                }
                "offset" => {
                    let o = self.numbers(v, k, &[3, 6])?;
                    let rot = if o.len() == 6 { Vector3::new(o[3], o[4], o[5]) } else { Vector3::zeros() };
                    let local = Pose::from_parts(
                        Translation3::new(o[0], o[1], o[2]),
                        UnitQuaternion::from_scaled_axis(rot),
                    );
                    // Offsets live in the hole frame, anchored at the start pose.
                    let hole_rot = Pose::from_parts(Translation3::identity(), ctx.hole.rotation);
                    let delta = hole_rot * local * hole_rot.inverse();
                    cmd.pose = Pose::from_parts(
                        Translation3::from(self.start_pose.translation.vector + delta.translation.vector),
                        delta.rotation * self.start_pose.rotation,
                    );
                }
                "stiffness" => {
                    let s = self.numbers(v, k, &[6])?;
                    if s.iter().any(|x| *x < 0.0) {
                        return Err(self
                            .origin
                            .error(rhai::Position::NONE, "`stiffness` must not be negative"));
                    }
                    let arr = [s[0], s[1], s[2], s[3], s[4], s[5]];
                    cmd.stiffness = diagonal6(&arr);
                    cmd.damping = damping_for(&cmd.stiffness, 1.0);
                }
                "damping_ratio" => {
                    let z = v.as_float().map_err(|_| {
                        self.origin.error(rhai::Position::NONE, "`damping_ratio` must be a number")
                    })?;
                    cmd.damping = damping_for(&cmd.stiffness, z);
                }
                other => {
                    return Err(self
                        .origin
                        .error(rhai::Position::NONE, format!("`tick` returned unknown key `{other}`")));
                }
            }
        }
        Ok(status)
    }
}

fn script_err(e: ScriptError) -> PluginError {
    PluginError::from_cause(e)
}

impl Primitive for ScriptPrimitive {
    fn start(&mut self, ctx: &TickContext<'_>) -> Result<(), PluginError> {
        self.started_s = ctx.time_s;
        self.start_pose = ctx.state.pose;
        if self.has_start {
            let _ = self.call("start", 0.0).map_err(script_err)?;
        }
        Ok(())
    }

    fn tick(&mut self, ctx: &TickContext<'_>, command: &mut Command) -> Result<Status, PluginError> {
        let out = self.call("tick", ctx.time_s - self.started_s).map_err(script_err)?;
        self.apply(out, ctx, command).map_err(script_err)
    }
}
