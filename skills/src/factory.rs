//! One factory type for every primitive of this crate.

use tacdiff_core::params::{ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::primitive::{Primitive, PrimitiveFactory};

/// A primitive factory from a name, a parameter table and a constructor.
pub struct SkillFactory {
    name: &'static str,
    description: &'static str,
    params: &'static [ParamSpec],
    make: fn(&Params) -> Result<Box<dyn Primitive>, PluginError>,
    runs_policy: bool,
}

impl SkillFactory {
    /// A factory.
    pub const fn new(
        name: &'static str,
        description: &'static str,
        params: &'static [ParamSpec],
        make: fn(&Params) -> Result<Box<dyn Primitive>, PluginError>,
    ) -> Self {
        Self { name, description, params, make, runs_policy: false }
    }

    /// The same factory, for a primitive whose command asks for the task's policy.
    pub const fn running_the_policy(self) -> Self {
        Self { runs_policy: true, ..self }
    }
}

impl PrimitiveFactory for SkillFactory {
    fn name(&self) -> &str {
        self.name
    }
    fn description(&self) -> &str {
        self.description
    }
    fn params(&self) -> &[ParamSpec] {
        self.params
    }
    fn create(&self, params: &Params) -> Result<Box<dyn Primitive>, PluginError> {
        (self.make)(params)
    }
    fn runs_policy(&self) -> bool {
        self.runs_policy
    }
}
