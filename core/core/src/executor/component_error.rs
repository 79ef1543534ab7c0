//! The error that ended a trial: which component failed, its name where known, and the cause.

use crate::error::{Cause, Chain};
use serde::{Serialize, Serializer};
use std::error::Error as StdError;
use std::fmt;
use std::sync::Arc;

/// The part of a trial that failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Component {
    /// A tree leaf that is a compiled or external primitive.
    Primitive,
    /// A tree leaf written as a Rhai script.
    Script,
    /// A tree `condition` node.
    Condition,
    /// The policy: its backend, its thread, or what it was given.
    Policy,
    /// The filter between the policy and the feed-forward.
    Filter,
    /// The robot driver (simulated or real).
    Driver,
    /// The task's extra success predicate.
    SuccessPredicate,
    /// The reference primitive that gives the equivalent action.
    EquivalentReference,
    /// The tree that labels a trial another tree drives ([`super::Executor::set_label_tree`]).
    LabelTree,
}

impl fmt::Display for Component {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Component::Primitive => "primitive",
            Component::Script => "script",
            Component::Condition => "condition",
            Component::Policy => "policy",
            Component::Filter => "filter",
            Component::Driver => "driver",
            Component::SuccessPredicate => "success predicate",
            Component::EquivalentReference => "equivalent reference",
            Component::LabelTree => "label tree",
        })
    }
}

/// Why a component ended the trial. Shown as its context, then the cause's chain (`policy:
/// model action width 5 is not 6`); with no context it shows as its cause (a driver's or a
/// tree's error, which already name themselves). Serialised as that text.
#[derive(Clone, Debug)]
pub struct ComponentError {
    /// Which component failed.
    pub component: Component,
    /// Its name where known (the tree node's label, the driver's plugin name).
    pub name: Option<String>,
    /// What the executor says before the cause (`policy`, `filter`), or the whole message when
    /// there is no cause.
    pub context: Option<String>,
    /// The error the component returned.
    pub source: Option<Cause>,
}

impl ComponentError {
    /// An error the executor describes itself (`the policy's thread could not be started`).
    pub fn message(component: Component, message: impl Into<String>) -> Self {
        Self { component, name: None, context: Some(message.into()), source: None }
    }

    /// A component's error, shown after `context` (`filter: ...`) or on its own.
    pub fn caused(
        component: Component,
        context: Option<&str>,
        e: impl StdError + Send + Sync + 'static,
    ) -> Self {
        Self { component, name: None, context: context.map(str::to_string), source: Some(Arc::new(e)) }
    }

    /// The same error, naming the component.
    pub fn named(mut self, name: impl Into<String>) -> Self {
        self.name = Some(name.into());
        self
    }

    /// The component's own error, if any (downcast it to classify: `PluginError`, `DriverError`,
    /// `NodeError`).
    pub fn cause(&self) -> Option<&(dyn StdError + Send + Sync + 'static)> {
        self.source.as_deref()
    }
}

impl fmt::Display for ComponentError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.context, &self.source) {
            (Some(c), _) => f.write_str(c),
            (None, Some(s)) => s.fmt(f),
            (None, None) => self.component.fmt(f),
        }
    }
}

impl StdError for ComponentError {
    fn source(&self) -> Option<&(dyn StdError + 'static)> {
        match (&self.context, &self.source) {
            (Some(_), Some(s)) => Some(s.as_ref() as &(dyn StdError + 'static)),
            // Shown as its cause: the cause's own cause comes next.
            (None, Some(s)) => s.source(),
            _ => None,
        }
    }
}

/// Equal when the same component failed the same way (the causes compared by their text).
impl PartialEq for ComponentError {
    fn eq(&self, other: &Self) -> bool {
        self.component == other.component
            && self.name == other.name
            && Chain(self).to_string() == Chain(other).to_string()
    }
}

impl Serialize for ComponentError {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(&Chain(self))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::PluginError;

    #[test]
    fn a_policy_error_keeps_its_cause_and_its_old_text() {
        let e = ComponentError::caused(
            Component::Policy,
            Some("policy"),
            PluginError::failed("width 5 is not 6"),
        );
        assert_eq!(Chain(&e).to_string(), "policy: width 5 is not 6");
        assert!(e.cause().and_then(|c| c.downcast_ref::<PluginError>()).is_some());
        let json = serde_json::to_string(&e).expect("serialises");
        assert_eq!(json, "\"policy: width 5 is not 6\"");
        let bare = ComponentError::caused(Component::Driver, None, PluginError::failed("driver fault"));
        assert_eq!(Chain(&bare).to_string(), "driver fault");
        assert_ne!(e, bare);
    }
}
