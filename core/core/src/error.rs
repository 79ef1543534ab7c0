//! The error a plugin returns, of every kind (driver, filter, policy, primitive): its own module
//! so the plugin traits and the registry that loads them both depend on it, not on each other.

use std::error::Error as StdError;
use std::fmt;
use std::sync::Arc;
use thiserror::Error;

/// A cause kept behind an error: shared, so the errors that hold one (and the trial-end reasons
/// built from them) stay `Clone`.
pub type Cause = Arc<dyn StdError + Send + Sync + 'static>;

/// A plugin failed.
#[derive(Debug, Error, Clone)]
pub enum PluginError {
    /// Parameters were rejected when building the plugin.
    #[error("invalid parameters: {0}")]
    Params(String),
    /// The plugin reported an error while running: what it was doing, and the cause when a
    /// library it called failed (reached through [`std::error::Error::source`]).
    #[error("{context}")]
    Failed {
        /// What failed, in the plugin's words.
        context: String,
        /// The error behind it, if any.
        #[source]
        source: Option<Cause>,
    },
    /// A library the plugin uses failed and its error says all there is to say: shown as that
    /// error, which stays reachable (downcast [`PluginError::cause`]) for callers that classify.
    #[error(transparent)]
    Library(Cause),
    /// The plugin panicked; the panic was caught at the boundary.
    #[error("plugin panicked: {0}")]
    Panicked(String),
    /// An external library could not be loaded.
    #[error("cannot load plugin {path}: {reason}")]
    Load {
        /// The library path.
        path: String,
        /// Why.
        reason: String,
    },
    /// An external library was built against another ABI version.
    #[error(
        "plugin {path} was built for tacdiff plugin API version {found}, this tacdiff speaks version {expected}; rebuild it against tacdiff-abi {expected}"
    )]
    VersionMismatch {
        /// The library path.
        path: String,
        /// The version the library reports.
        found: u32,
        /// The host's version.
        expected: u32,
    },
}

impl PluginError {
    /// A failure the plugin describes itself, with no error behind it.
    pub fn failed(context: impl Into<String>) -> Self {
        PluginError::Failed { context: context.into(), source: None }
    }

    /// A failure of a library the plugin called, kept as the cause.
    pub fn from_cause(e: impl StdError + Send + Sync + 'static) -> Self {
        PluginError::Library(Arc::new(e))
    }

    /// A failure with what the plugin was doing (`context`) and the library error behind it.
    pub fn with_context(context: impl Into<String>, e: impl StdError + Send + Sync + 'static) -> Self {
        PluginError::Failed { context: context.into(), source: Some(Arc::new(e)) }
    }

    /// The library error this failure wraps, if any (downcast it to classify).
    pub fn cause(&self) -> Option<&(dyn StdError + Send + Sync + 'static)> {
        match self {
            PluginError::Library(c) | PluginError::Failed { source: Some(c), .. } => Some(c.as_ref()),
            _ => None,
        }
    }
}

/// Equal when of the same kind with the same text (causes compared by their chain's text: a
/// library error need not be comparable).
impl PartialEq for PluginError {
    fn eq(&self, other: &Self) -> bool {
        std::mem::discriminant(self) == std::mem::discriminant(other)
            && Chain(self).to_string() == Chain(other).to_string()
    }
}

/// An error and its causes on one line, `outer: inner: root`, as reports and logs print it. A
/// cause whose text is already written (an error that both shows and keeps its cause, such as
/// a located tree error) is not repeated.
pub struct Chain<'a>(pub &'a (dyn StdError + 'static));

impl fmt::Display for Chain<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut written = self.0.to_string();
        let mut next = self.0.source();
        while let Some(e) = next {
            let text = e.to_string();
            if !written.contains(&text) {
                written.push_str(": ");
                written.push_str(&text);
            }
            next = e.source();
        }
        f.write_str(&written)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Error)]
    #[error("disk on fire")]
    struct Root;

    #[test]
    fn a_failure_keeps_its_cause_and_prints_the_chain() {
        let e = PluginError::with_context("cannot read the model", Root);
        assert_eq!(e.to_string(), "cannot read the model");
        assert!(e.cause().is_some_and(|c| c.downcast_ref::<Root>().is_some()));
        assert_eq!(Chain(&e).to_string(), "cannot read the model: disk on fire");
        let shown = PluginError::from_cause(Root);
        assert_eq!(shown.to_string(), "disk on fire");
        assert_eq!(Chain(&shown).to_string(), "disk on fire");
        assert_eq!(Chain(&PluginError::failed("no model")).to_string(), "no model");
        assert_eq!(PluginError::failed("no model"), PluginError::failed("no model"));
        assert_ne!(PluginError::failed("disk on fire"), shown);
    }
}
