//! All plugins known to one run, by kind and name.

use crate::driver::DriverFactory;
use crate::filter::FilterFactory;
use crate::params::ParamSpec;
use crate::plugin::{ExternalDriverFactory, ExternalPrimitiveFactory, PluginError, load_library};
use crate::policy::PolicyFactory;
use crate::primitive::PrimitiveFactory;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The four plugin kinds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PluginKind {
    /// A policy backend.
    Policy,
    /// A feed-forward filter.
    Filter,
    /// A robot driver.
    Driver,
    /// A tree primitive.
    Primitive,
}

impl PluginKind {
    /// Lower-case name.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Policy => "policy",
            Self::Filter => "filter",
            Self::Driver => "driver",
            Self::Primitive => "primitive",
        }
    }
}

/// Where a plugin came from.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum PluginSource {
    /// Compiled into the binary.
    BuiltIn,
    /// Loaded from a shared library.
    Library(PathBuf),
}

impl std::fmt::Display for PluginSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::BuiltIn => write!(f, "built-in"),
            Self::Library(p) => write!(f, "{}", p.display()),
        }
    }
}

/// One row of `tacdiff plugins`.
#[derive(Clone, Debug, Serialize)]
pub struct PluginEntry {
    /// Name used in task and tree files.
    pub name: String,
    /// Kind.
    pub kind: PluginKind,
    /// ABI version (built-ins speak the host's).
    pub api_version: u32,
    /// `built-in` or the library path.
    pub source: String,
    /// One-line description.
    pub description: String,
}

/// The plugins available to a run.
#[derive(Default, Clone)]
pub struct Registry {
    policies: BTreeMap<String, (Arc<dyn PolicyFactory>, PluginSource)>,
    filters: BTreeMap<String, (Arc<dyn FilterFactory>, PluginSource)>,
    drivers: BTreeMap<String, (Arc<dyn DriverFactory>, PluginSource)>,
    primitives: BTreeMap<String, (Arc<dyn PrimitiveFactory>, PluginSource)>,
}

impl Registry {
    /// An empty registry.
    pub fn new() -> Self {
        Self::default()
    }

    /// Registers a built-in policy backend.
    pub fn add_policy(&mut self, f: Arc<dyn PolicyFactory>, source: PluginSource) {
        self.policies.insert(f.name().to_string(), (f, source));
    }

    /// Registers a filter.
    pub fn add_filter(&mut self, f: Arc<dyn FilterFactory>, source: PluginSource) {
        self.filters.insert(f.name().to_string(), (f, source));
    }

    /// Registers a driver.
    pub fn add_driver(&mut self, f: Arc<dyn DriverFactory>, source: PluginSource) {
        self.drivers.insert(f.name().to_string(), (f, source));
    }

    /// Registers a primitive.
    pub fn add_primitive(&mut self, f: Arc<dyn PrimitiveFactory>, source: PluginSource) {
        self.primitives.insert(f.name().to_string(), (f, source));
    }

    /// Looks up a policy backend.
    pub fn policy(&self, name: &str) -> Option<&Arc<dyn PolicyFactory>> {
        self.policies.get(name).map(|(f, _)| f)
    }

    /// Looks up a filter.
    pub fn filter(&self, name: &str) -> Option<&Arc<dyn FilterFactory>> {
        self.filters.get(name).map(|(f, _)| f)
    }

    /// Looks up a driver.
    pub fn driver(&self, name: &str) -> Option<&Arc<dyn DriverFactory>> {
        self.drivers.get(name).map(|(f, _)| f)
    }

    /// Looks up a primitive.
    pub fn primitive(&self, name: &str) -> Option<&Arc<dyn PrimitiveFactory>> {
        self.primitives.get(name).map(|(f, _)| f)
    }

    /// Names of all plugins of a kind (for "expected one of" messages).
    pub fn names(&self, kind: PluginKind) -> Vec<String> {
        match kind {
            PluginKind::Policy => self.policies.keys().cloned().collect(),
            PluginKind::Filter => self.filters.keys().cloned().collect(),
            PluginKind::Driver => self.drivers.keys().cloned().collect(),
            PluginKind::Primitive => self.primitives.keys().cloned().collect(),
        }
    }

    /// Parameter specs of a plugin, if it is known.
    pub fn params(&self, kind: PluginKind, name: &str) -> Option<&[ParamSpec]> {
        match kind {
            PluginKind::Policy => self.policies.get(name).map(|(f, _)| f.params()),
            PluginKind::Filter => self.filters.get(name).map(|(f, _)| f.params()),
            PluginKind::Driver => self.drivers.get(name).map(|(f, _)| f.params()),
            PluginKind::Primitive => self.primitives.get(name).map(|(f, _)| f.params()),
        }
    }

    /// Every plugin, sorted by kind then name.
    pub fn entries(&self) -> Vec<PluginEntry> {
        fn row(name: &str, kind: PluginKind, desc: &str, source: &PluginSource) -> PluginEntry {
            PluginEntry {
                name: name.to_string(),
                kind,
                api_version: tacdiff_abi::API_VERSION,
                source: source.to_string(),
                description: desc.to_string(),
            }
        }
        let mut out = Vec::new();
        for (n, (f, s)) in &self.policies {
            out.push(row(n, PluginKind::Policy, f.description(), s));
        }
        for (n, (f, s)) in &self.filters {
            out.push(row(n, PluginKind::Filter, f.description(), s));
        }
        for (n, (f, s)) in &self.drivers {
            out.push(row(n, PluginKind::Driver, f.description(), s));
        }
        for (n, (f, s)) in &self.primitives {
            out.push(row(n, PluginKind::Primitive, f.description(), s));
        }
        out.sort_by(|a, b| (a.kind, &a.name).cmp(&(b.kind, &b.name)));
        out
    }

    /// Loads one external library and registers what it exports.
    pub fn load(&mut self, path: &Path) -> Result<PluginEntry, PluginError> {
        let lib = load_library(path)?;
        let entry = PluginEntry {
            name: lib.name().to_string(),
            kind: lib.kind(),
            api_version: lib.api_version(),
            source: path.display().to_string(),
            description: lib.description().to_string(),
        };
        let source = PluginSource::Library(path.to_path_buf());
        match lib.kind() {
            PluginKind::Filter => self.add_filter(Arc::new(lib), source),
            PluginKind::Policy => self.add_policy(Arc::new(lib), source),
            PluginKind::Driver => self.add_driver(Arc::new(ExternalDriverFactory::new(lib, path)?), source),
            PluginKind::Primitive => {
                self.add_primitive(Arc::new(ExternalPrimitiveFactory::new(lib, path)?), source)
            }
        }
        Ok(entry)
    }

    /// Loads every `*.so` (or platform equivalent) in the folders of `TACDIFF_PLUGIN_PATH`
    /// (colon-separated). Returns the libraries that failed, with their errors, without stopping.
    pub fn discover(&mut self) -> Vec<PluginError> {
        discoverable().iter().filter_map(|p| self.load(p).err()).collect()
    }
}

/// The libraries [`Registry::discover`] would load, without opening any.
pub fn discoverable() -> Vec<PathBuf> {
    let mut out = Vec::new();
    let Some(var) = std::env::var_os("TACDIFF_PLUGIN_PATH") else {
        return out;
    };
    for dir in std::env::split_paths(&var) {
        let Ok(rd) = std::fs::read_dir(&dir) else {
            continue;
        };
        let mut paths: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
        paths.sort();
        out.extend(
            paths
                .into_iter()
                .filter(|p| p.extension().and_then(|e| e.to_str()) == Some(std::env::consts::DLL_EXTENSION)),
        );
    }
    out
}
