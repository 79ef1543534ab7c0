//! An external filter plugin for tacdiff: a first-order low-pass on the feed-forward wrench,
//! y += (dt / (T + dt)) (x - y), ticked at 1 kHz.
//!
//! Build it with `cargo build --release`, then load it with
//! `tacdiff plugins --load target/release/libtacdiff_example_filter.so` or by listing the file in
//! a task's `plugins:`. See doc/plugins.md.

use tacdiff_abi::ExportFilter;
use tacdiff_abi::params::{ParamError, Params};

/// The filter's state.
pub struct LowPass {
    gain: f64,
    value: [f64; 6],
}

impl ExportFilter for LowPass {
    fn create(params_json: &str) -> Result<Self, String> {
        let params = Params::parse(params_json)?;
        params.only(&["time_constant_s"])?;
        let tau = params.number("time_constant_s", 0.005)?;
        if tau < 0.0 {
            let why = format!("must be a non-negative number of seconds, got {tau}");
            return Err(ParamError::for_key("time_constant_s", why).into());
        }
        let dt = 0.001;
        Ok(Self { gain: dt / (tau + dt), value: [0.0; 6] })
    }

    fn reset(&mut self, initial: &[f64; 6]) {
        self.value = *initial;
    }

    fn step(&mut self, target: &[f64; 6]) -> [f64; 6] {
        // A plugin bug made loud on purpose: the host catches this panic at the boundary and
        // stops the trial with the message, instead of the process aborting.
        assert!(target.iter().all(|x| x.is_finite()), "low_pass: non-finite target {target:?}");
        for (y, x) in self.value.iter_mut().zip(target) {
            *y += self.gain * (x - *y);
        }
        self.value
    }
}

#[cfg(not(feature = "simulate-abi-mismatch"))]
tacdiff_abi::export_filter!(
    LowPass,
    "low_pass",
    "first-order low-pass, time constant `time_constant_s` (example external plugin)"
);

#[cfg(feature = "simulate-abi-mismatch")]
tacdiff_abi::export_filter!(
    LowPass,
    "low_pass",
    "first-order low-pass built with a wrong ABI version (test fixture)",
    tacdiff_abi::API_VERSION + 1
);
