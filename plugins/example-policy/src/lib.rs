//! An external policy plugin for tacdiff: force tracking. It pushes the peg along the tool (TCP)
//! z axis so that the measured contact force along that axis settles at `target_force_n`, and
//! yields sideways to the measured lateral contact force.
//!
//! Each call reads o_curr, the first 18 of the 36 input values (f_ext, tau_ext in the TCP frame
//! first), and returns the feed-forward wrench F_df [N, Nm] in the TCP frame:
//!
//! - axial contact force c = -f_ext,z (the surface pushes back against the peg);
//! - error e = target_force_n - c, integrated over the call period 1 / `rate_hz`;
//! - F_df,z = target_force_n + force_gain e + integral_gain_per_s * integral(e), held within
//!   [0, max_force_n] (it never pulls back), and the integral frozen while the push is held at a
//!   bound (no wind-up);
//! - F_df,x,y = lateral_compliance f_ext,x,y: under a lateral stiffness K the peg then gives way as
//!   if the stiffness were K / (1 + lateral_compliance).
//!
//! Build it with `cargo build --release`, load it with
//! `tacdiff plugins --load target/release/libtacdiff_example_policy.so` or by listing the file in
//! a task's `plugins:`, and select it with `policy: {backend: force_tracking}`. See doc/plugins.md.

use tacdiff_abi::ExportPolicy;
use tacdiff_abi::params::{ParamError, Params};

const KEYS: [&str; 6] =
    ["target_force_n", "force_gain", "integral_gain_per_s", "max_force_n", "lateral_compliance", "rate_hz"];

/// The law's parameters and its one state, the integrated force error.
pub struct ForceTracking {
    target_n: f64,
    gain: f64,
    integral_gain_per_s: f64,
    max_n: f64,
    lateral: f64,
    dt_s: f64,
    integral_n_s: f64,
}

/// Reads number `key` and checks `min <= value <= max`.
fn bounded(p: &Params, key: &str, default: f64, min: f64, max: f64) -> Result<f64, ParamError> {
    let v = p.number(key, default)?;
    if (min..=max).contains(&v) {
        Ok(v)
    } else {
        Err(ParamError::for_key(key, format!("must lie in [{min}, {max}], got {v}")))
    }
}

impl ExportPolicy for ForceTracking {
    fn create(params_json: &str) -> Result<Self, String> {
        let p = Params::parse(params_json)?;
        p.only(&KEYS)?;
        let max_n = bounded(&p, "max_force_n", 20.0, 0.0, 200.0)?;
        let target_n = bounded(&p, "target_force_n", 5.0, 0.0, max_n)?;
        Ok(Self {
            target_n,
            gain: bounded(&p, "force_gain", 0.5, 0.0, 10.0)?,
            integral_gain_per_s: bounded(&p, "integral_gain_per_s", 5.0, 0.0, 1000.0)?,
            max_n,
            lateral: bounded(&p, "lateral_compliance", 1.0, 0.0, 100.0)?,
            dt_s: 1.0 / bounded(&p, "rate_hz", 1000.0, 1.0, 10000.0)?,
            integral_n_s: 0.0,
        })
    }

    fn reset(&mut self, _seed: u64) {
        // Deterministic: the seed has nothing to seed, but a new trial starts with no history.
        self.integral_n_s = 0.0;
    }

    fn act(&mut self, input: &[f32; 36]) -> Result<[f32; 6], String> {
        let f_ext = [f64::from(input[0]), f64::from(input[1]), f64::from(input[2])];
        if !f_ext.iter().all(|v| v.is_finite()) {
            return Err(format!("force_tracking: non-finite external force {f_ext:?}"));
        }
        let error_n = self.target_n - (-f_ext[2]);
        let integral = self.integral_n_s + error_n * self.dt_s;
        let push = self.target_n + self.gain * error_n + self.integral_gain_per_s * integral;
        let held = push.clamp(0.0, self.max_n);
        if held == push {
            self.integral_n_s = integral;
        }
        let lateral = |f: f64| (self.lateral * f).clamp(-self.max_n, self.max_n) as f32;
        Ok([lateral(f_ext[0]), lateral(f_ext[1]), held as f32, 0.0, 0.0, 0.0])
    }
}

tacdiff_abi::export_policy!(
    ForceTracking,
    "force_tracking",
    "pushes along the tool axis to a target contact force `target_force_n`, compliant sideways (example external plugin)"
);

#[cfg(test)]
mod tests;
