//! The `constant` policy backend: one fixed feed-forward wrench F_df, whatever the observation.
//!
//! With the default (zero) it measures what a policy tree does without its policy: the
//! primitive's own spring-damper around its set-point alone. That is the floor a trained policy
//! has to beat in the same tree. A non-zero wrench gives, for example, the released experiment
//! script's constant push beside the policy.

#![warn(missing_docs)]

use tacdiff_core::observation::PolicyInput;
use tacdiff_core::params::{Param, ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::policy::{Policy, PolicyFactory, PolicyOutput};

const WRENCH: Param<[f64; 6]> = Param::vector(
    "wrench",
    "N, Nm",
    &[0.0; 6],
    -1000.0,
    1000.0,
    "the feed-forward wrench [fx, fy, fz, tx, ty, tz] in the TCP frame, every call",
);

/// Parameters of the backend.
pub const PARAMS: &[ParamSpec] = &[WRENCH.spec()];

/// A policy returning the same wrench on every call.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConstantPolicy {
    wrench: PolicyOutput,
}

impl ConstantPolicy {
    /// The policy of a wrench [N, Nm].
    pub fn new(wrench: [f64; 6]) -> Self {
        Self { wrench: wrench.map(|v| v as f32) }
    }
}

impl Policy for ConstantPolicy {
    fn reset(&mut self, _seed: u64) {}

    fn act(&mut self, _input: &PolicyInput) -> Result<PolicyOutput, PluginError> {
        Ok(self.wrench)
    }
}

/// The `constant` backend.
#[derive(Clone, Copy, Debug, Default)]
pub struct ConstantFactory;

impl PolicyFactory for ConstantFactory {
    fn name(&self) -> &str {
        "constant"
    }
    fn description(&self) -> &str {
        "one fixed feed-forward wrench (zero by default): the policy tree without a policy"
    }
    fn params(&self) -> &[ParamSpec] {
        PARAMS
    }
    fn create(&self, params: &Params) -> Result<Box<dyn Policy>, PluginError> {
        Ok(Box::new(ConstantPolicy::new(params.get(WRENCH))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_call_returns_the_configured_wrench() {
        let mut p = ConstantPolicy::new([1.0, -2.0, 8.0, 0.0, 0.5, -0.25]);
        p.reset(3);
        let input: PolicyInput = [0.0; 36];
        for _ in 0..3 {
            assert_eq!(p.act(&input).expect("act"), [1.0, -2.0, 8.0, 0.0, 0.5, -0.25]);
        }
    }
}
