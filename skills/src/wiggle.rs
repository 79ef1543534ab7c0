//! `wiggle`: a search by oscillating feed-forward wrench and set-point rotation while pushing
//! (the reference skill's phase p2, parameters search_a, search_f, search_phi, f_push).

use crate::factory::SkillFactory;
use crate::impedance::{self, Impedance};
use crate::motion::{set_impedance, still};
use std::f64::consts::{FRAC_PI_2, TAU};
use tacdiff_core::command::Command;
use tacdiff_core::nalgebra::{UnitQuaternion, Vector3};
use tacdiff_core::params::{Param, ParamDefault, ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::primitive::{Primitive, Status, TickContext};
use tacdiff_core::spatial::{Pose, Wrench};

const AMPLITUDE: Param<[f64; 6]> = Param::vector(
    "amplitude",
    "N, Nm",
    &[5.0, 5.0, 0.0, 0.5, 0.5, 0.0],
    0.0,
    100.0,
    "feed-forward oscillation amplitude per axis (TCP frame)",
);
const FREQUENCY: Param<[f64; 6]> = Param::vector(
    "frequency_hz",
    "Hz",
    &[1.2, 1.2, 0.0, 1.2, 1.2, 0.0],
    0.0,
    20.0,
    "oscillation frequency per axis",
);
const PHASE: Param<[f64; 6]> = Param::vector(
    "phase_rad",
    "rad",
    &[0.0, FRAC_PI_2, 0.0, 0.0, FRAC_PI_2, 0.0],
    -7.0,
    7.0,
    "oscillation phase per axis",
);
const ROTATION_AMPLITUDE: Param<[f64; 3]> = Param::vector(
    "rotation_amplitude_rad",
    "rad",
    &[0.0, 0.0, 0.0],
    0.0,
    0.2,
    "set-point rotation amplitude about the hole frame's x, y, z",
);
const ROTATION_FREQUENCY: Param<[f64; 3]> = Param::vector(
    "rotation_frequency_hz",
    "Hz",
    &[0.0, 0.0, 0.0],
    0.0,
    20.0,
    "set-point rotation frequency per axis",
);
const PUSH: Param<f64> = Param::scalar("push_n", "N", 5.0, 0.0, 100.0, "constant push along the TCP z axis");
const DEPTH: Param<f64> =
    Param::scalar("depth_m", "m", 0.0, 0.0, 1.0, "success at this depth (0: never, run until halted)");
const STIFFNESS: Param<[f64; 6]> =
    impedance::STIFFNESS.with_default(ParamDefault::Vector(&[500.0, 500.0, 0.0, 50.0, 50.0, 50.0]));

const PARAMS: &[ParamSpec] = &[
    AMPLITUDE.spec(),
    FREQUENCY.spec(),
    PHASE.spec(),
    ROTATION_AMPLITUDE.spec(),
    ROTATION_FREQUENCY.spec(),
    PUSH.spec(),
    DEPTH.spec(),
    STIFFNESS.spec(),
    impedance::DAMPING_RATIO.spec(),
];

/// The wiggle primitive.
pub struct Wiggle {
    amplitude: [f64; 6],
    frequency: [f64; 6],
    phase: [f64; 6],
    rot_amplitude: [f64; 3],
    rot_frequency: [f64; 3],
    push: f64,
    depth: f64,
    stiffness: [f64; 6],
    zeta: f64,
    anchor: Pose,
    started_s: f64,
}

pub(crate) fn factory() -> SkillFactory {
    SkillFactory::new(
        "wiggle",
        "search by an oscillating feed-forward wrench and set-point rotation while pushing (reference phase p2)",
        PARAMS,
        |p: &Params| {
            let Impedance { stiffness, damping_ratio: zeta } = Impedance::read(p);
            Ok(Box::new(Wiggle {
                amplitude: p.get(AMPLITUDE),
                frequency: p.get(FREQUENCY),
                phase: p.get(PHASE),
                rot_amplitude: p.get(ROTATION_AMPLITUDE),
                rot_frequency: p.get(ROTATION_FREQUENCY),
                push: p.get(PUSH),
                depth: p.get(DEPTH),
                stiffness,
                zeta,
                anchor: Pose::identity(),
                started_s: 0.0,
            }))
        },
    )
}

impl Primitive for Wiggle {
    fn start(&mut self, ctx: &TickContext<'_>) -> Result<(), PluginError> {
        self.anchor = Pose::from_parts(ctx.state.pose.translation, ctx.hole.rotation);
        self.started_s = ctx.time_s;
        Ok(())
    }

    fn tick(&mut self, ctx: &TickContext<'_>, cmd: &mut Command) -> Result<Status, PluginError> {
        let t = ctx.time_s - self.started_s;
        let mut w = [0.0; 6];
        for (i, wi) in w.iter_mut().enumerate() {
            *wi = self.amplitude[i] * (TAU * self.frequency[i] * t + self.phase[i]).sin();
        }
        w[2] += self.push;
        let r = Vector3::from_fn(|i, _| self.rot_amplitude[i] * (TAU * self.rot_frequency[i] * t).sin());
        // Rotate the set-point about the hole frame's own axes.
        let rotation = self.anchor.rotation * UnitQuaternion::from_scaled_axis(r);
        still(cmd, Pose::from_parts(self.anchor.translation, rotation), Wrench::from(w));
        set_impedance(cmd, &self.stiffness, self.zeta);
        Ok(if self.depth > 0.0 && ctx.depth_m >= self.depth { Status::Success } else { Status::Running })
    }
}
