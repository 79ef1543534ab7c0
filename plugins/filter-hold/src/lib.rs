//! Zero-order hold: F_ff is the policy's latest output, unchanged until the next one arrives.
//! The paper's "no filter" ablation (DF_xN).
#![warn(missing_docs)]

use tacdiff_core::filter::{Filter, FilterFactory};
use tacdiff_core::params::{ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::spatial::Wrench;

/// The hold filter.
#[derive(Clone, Debug, Default)]
pub struct HoldFilter;

impl Filter for HoldFilter {
    fn reset(&mut self, _initial: &Wrench) {}

    fn step(&mut self, target: &Wrench) -> Result<Wrench, PluginError> {
        Ok(*target)
    }
}

/// Factory registered as `hold`.
#[derive(Debug, Default)]
pub struct HoldFilterFactory;

impl FilterFactory for HoldFilterFactory {
    fn name(&self) -> &str {
        "hold"
    }
    fn description(&self) -> &str {
        "zero-order hold of the policy output (the paper's no-filter ablation)"
    }
    fn params(&self) -> &[ParamSpec] {
        &[]
    }
    fn create(&self, _params: &Params) -> Result<Box<dyn Filter>, PluginError> {
        Ok(Box::new(HoldFilter))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_is_the_held_input() {
        let mut f = HoldFilter;
        let w = Wrench::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0);
        assert_eq!(f.step(&w), Ok(w));
    }
}
