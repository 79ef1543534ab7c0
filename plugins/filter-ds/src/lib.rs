//! The paper's dynamic-system filter (Section III-D):
//!
//! F_ff'' = alpha (beta (F_df - F_ff) - F_ff')
//!
//! read with a unit time step per 1 ms control tick: `v += alpha (beta (F_df - F) - v); F += v`.
//! At the paper's alpha = 0.9, beta = 0.3 the discrete system's poles are 0.684 and 0.146 (real:
//! no overshoot), so a step settles to 2 % in about 10 ticks (10 ms). Read as a continuous law in
//! seconds, the same constants would lag by seconds, which cannot be what the paper meant.
#![warn(missing_docs)]

use tacdiff_core::filter::{Filter, FilterFactory};
use tacdiff_core::params::{Param, ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::spatial::Wrench;

/// The dynamic-system filter.
#[derive(Clone, Debug)]
pub struct DynamicSystemFilter {
    alpha: f64,
    beta: f64,
    value: Wrench,
    rate: Wrench,
}

impl DynamicSystemFilter {
    /// A filter at rest at zero.
    pub fn new(alpha: f64, beta: f64) -> Self {
        Self { alpha, beta, value: Wrench::zeros(), rate: Wrench::zeros() }
    }

    /// One tick towards `target`.
    pub fn advance(&mut self, target: &Wrench) -> Wrench {
        self.rate += self.alpha * (self.beta * (target - self.value) - self.rate);
        self.value += self.rate;
        self.value
    }
}

impl Filter for DynamicSystemFilter {
    fn reset(&mut self, initial: &Wrench) {
        self.value = *initial;
        self.rate = Wrench::zeros();
    }

    fn step(&mut self, target: &Wrench) -> Result<Wrench, PluginError> {
        Ok(self.advance(target))
    }
}

const ALPHA: Param<f64> =
    Param::scalar("alpha", "1", 0.9, 0.0, 2.0, "gain alpha; the discrete filter is stable for 0 < alpha < 2")
        .open_range();
const BETA: Param<f64> =
    Param::scalar("beta", "1", 0.3, 0.0, 4.0, "stiffness beta towards the target, per tick").open_range();

const PARAMS: &[ParamSpec] = &[ALPHA.spec(), BETA.spec()];

/// Factory registered as `ds`.
#[derive(Debug, Default)]
pub struct DynamicSystemFilterFactory;

impl FilterFactory for DynamicSystemFilterFactory {
    fn name(&self) -> &str {
        "ds"
    }
    fn description(&self) -> &str {
        "dynamic-system filter of the paper: F_ff'' = alpha (beta (F_df - F_ff) - F_ff') per 1 ms tick"
    }
    fn params(&self) -> &[ParamSpec] {
        PARAMS
    }
    fn create(&self, params: &Params) -> Result<Box<dyn Filter>, PluginError> {
        Ok(Box::new(DynamicSystemFilter::new(params.get(ALPHA), params.get(BETA))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(x: f64) -> Wrench {
        Wrench::from_element(x)
    }

    #[test]
    fn step_settles_in_about_ten_ms_without_overshoot() {
        let mut f = DynamicSystemFilter::new(0.9, 0.3);
        let mut out = Vec::new();
        for _ in 0..50 {
            out.push(f.advance(&unit(1.0))[0]);
        }
        let peak = out.iter().cloned().fold(f64::MIN, f64::max);
        let settle = out.iter().rposition(|y| (y - 1.0).abs() > 0.02).map_or(0, |i| i + 1);
        assert!(peak < 1.10, "overshoot {:.1} %", (peak - 1.0) * 100.0);
        assert!((8..=13).contains(&settle), "settles at tick {settle}");
    }

    #[test]
    fn a_141_8_hz_staircase_comes_out_smooth() {
        // DF3's rate on the paper's GPU: a new F_df every 1000 / 141.8 = 7.05 ticks.
        let mut f = DynamicSystemFilter::new(0.9, 0.3);
        let period = 1000.0 / 141.8;
        let level = |k: usize| {
            let n = (k as f64 / period).floor();
            (n * 0.9).sin() * 5.0 // a wandering staircase of +-5 N
        };
        let (mut max_in_jump, mut max_out_jump, mut prev_in, mut prev_out) = (0.0f64, 0.0f64, 0.0, 0.0);
        let mut max_out_curv = 0.0f64;
        let mut prev_jump = 0.0;
        for k in 0..2000 {
            let x = level(k);
            let y = f.advance(&unit(x))[0];
            if k > 0 {
                max_in_jump = max_in_jump.max((x - prev_in).abs());
                let jump = y - prev_out;
                max_out_jump = max_out_jump.max(jump.abs());
                max_out_curv = max_out_curv.max((jump - prev_jump).abs());
                prev_jump = jump;
            }
            prev_in = x;
            prev_out = y;
        }
        // The hold jumps by up to ~10 N in one tick; the filter spreads each jump over many ticks.
        assert!(max_out_jump < 0.35 * max_in_jump, "{max_out_jump} vs {max_in_jump}");
        assert!(max_out_curv < 0.35 * max_in_jump, "{max_out_curv}");
    }

    #[test]
    fn reset_starts_at_the_given_value_at_rest() {
        let mut f = DynamicSystemFilter::new(0.9, 0.3);
        f.reset(&unit(2.0));
        let y = f.advance(&unit(2.0));
        assert_eq!(y, unit(2.0));
    }
}
