//! `wiggle`: a search by oscillating feed-forward wrench and set-point rotation while pushing
//! (the reference skill's phase p2, parameters search_a, search_f, search_phi, f_push).

use crate::factory::SkillFactory;
use crate::motion::{impedance, set_impedance, still};
use std::f64::consts::{FRAC_PI_2, TAU};
use tacdiff_core::command::Command;
use tacdiff_core::nalgebra::{UnitQuaternion, Vector3};
use tacdiff_core::params::{ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::primitive::{Primitive, Status, TickContext};
use tacdiff_core::spatial::{Pose, Wrench};

const PARAMS: &[ParamSpec] = &[
    ParamSpec::vector(
        "amplitude",
        "N, Nm",
        &[5.0, 5.0, 0.0, 0.5, 0.5, 0.0],
        0.0,
        100.0,
        "feed-forward oscillation amplitude per axis (TCP frame)",
    ),
    ParamSpec::vector(
        "frequency_hz",
        "Hz",
        &[1.2, 1.2, 0.0, 1.2, 1.2, 0.0],
        0.0,
        20.0,
        "oscillation frequency per axis",
    ),
    ParamSpec::vector(
        "phase_rad",
        "rad",
        &[0.0, FRAC_PI_2, 0.0, 0.0, FRAC_PI_2, 0.0],
        -7.0,
        7.0,
        "oscillation phase per axis",
    ),
    ParamSpec::vector(
        "rotation_amplitude_rad",
        "rad",
        &[0.0, 0.0, 0.0],
        0.0,
        0.2,
        "set-point rotation amplitude about the hole frame's x, y, z",
    ),
    ParamSpec::vector(
        "rotation_frequency_hz",
        "Hz",
        &[0.0, 0.0, 0.0],
        0.0,
        20.0,
        "set-point rotation frequency per axis",
    ),
    ParamSpec::scalar("push_n", "N", 5.0, 0.0, 100.0, "constant push along the TCP z axis"),
    ParamSpec::scalar("depth_m", "m", 0.0, 0.0, 1.0, "success at this depth (0: never, run until halted)"),
    ParamSpec::vector(
        "stiffness",
        "N/m, Nm/rad",
        &[500.0, 500.0, 0.0, 50.0, 50.0, 50.0],
        0.0,
        1e5,
        "Cartesian stiffness K",
    ),
    ParamSpec::scalar("damping_ratio", "1", 1.0, 0.0, 5.0, "damping D = 2 zeta sqrt(K)"),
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
            let (stiffness, zeta) = impedance(p);
            Ok(Box::new(Wiggle {
                amplitude: p.vector::<6>("amplitude"),
                frequency: p.vector::<6>("frequency_hz"),
                phase: p.vector::<6>("phase_rad"),
                rot_amplitude: p.vector::<3>("rotation_amplitude_rad"),
                rot_frequency: p.vector::<3>("rotation_frequency_hz"),
                push: p.scalar("push_n"),
                depth: p.scalar("depth_m"),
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
