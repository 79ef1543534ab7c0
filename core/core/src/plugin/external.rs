//! External plugins: `cdylib`s loaded with libloading through one C-ABI entry symbol.

use crate::filter::{Filter, FilterFactory};
use crate::observation::PolicyInput;
use crate::params::{ParamSpec, Params};
use crate::plugin::{PluginError, PluginKind};
use crate::policy::{Policy, PolicyFactory, PolicyOutput};
use crate::spatial::Wrench;
use std::ffi::{CStr, c_void};
use std::path::Path;
use std::sync::Arc;
use tacdiff_abi::{
    API_VERSION, ENTRY_SYMBOL, EntryFn, FilterVTable, PluginDescriptor, PolicyVTable, STATUS_OK,
    STATUS_PANIC, kind,
};

/// A loaded plugin library. Instances keep it alive through an `Arc`.
#[derive(Clone)]
pub struct ExternalLibrary {
    inner: Arc<Loaded>,
}

struct Loaded {
    // Field order matters: the vtable pointers die with the library, which is dropped last.
    name: String,
    description: String,
    kind: PluginKind,
    api_version: u32,
    vtable: *const c_void,
    _lib: libloading::Library,
}

// SAFETY: the vtable points at immutable statics of the library; every entry is thread-safe by the
// ABI's contract (instances are used from one thread at a time).
unsafe impl Send for Loaded {}
// SAFETY: as above.
unsafe impl Sync for Loaded {}

/// An error and its causes: libloading says "dlopen failed" and keeps the system's reason (`file
/// too short`, `invalid ELF header`) as the source.
fn with_sources(e: &dyn std::error::Error) -> String {
    let mut msg = e.to_string();
    let mut cur = e.source();
    while let Some(s) = cur {
        let text = s.to_string();
        if !msg.contains(&text) {
            msg = format!("{msg}: {text}");
        }
        cur = s.source();
    }
    msg
}

/// Loads `path`, checks its API version and kind.
pub fn load_library(path: &Path) -> Result<ExternalLibrary, PluginError> {
    let shown = path.display().to_string();
    let load_err = |reason: String| PluginError::Load { path: shown.clone(), reason };
    if !path.exists() {
        return Err(load_err("no such file".into()));
    }
    // dlopen searches the system's library path for a bare name (`libx.so`), not the current
    // folder; the user named a file, so that file is what gets opened.
    let file = if path.components().count() == 1 { Path::new(".").join(path) } else { path.to_path_buf() };
    // SAFETY: loading a library runs its initialisers; that is the trust a user gives a plugin.
    let lib = unsafe { libloading::Library::new(&file) }.map_err(|e| load_err(with_sources(&e)))?;
    // SAFETY: the symbol's type is fixed by the ABI.
    let entry: libloading::Symbol<'_, EntryFn> = unsafe { lib.get(ENTRY_SYMBOL) }.map_err(|e| {
        load_err(format!(
            "it exports no `tacdiff_plugin_entry` symbol ({}): is it a tacdiff plugin?",
            with_sources(&e)
        ))
    })?;
    // SAFETY: calling the entry point; it returns a pointer to a static descriptor.
    let desc_ptr = unsafe { entry() };
    if desc_ptr.is_null() {
        return Err(load_err("its entry point returned no descriptor".into()));
    }
    // Read only the version first: its offset is the one thing every ABI version shares.
    // SAFETY: `api_version` is the first field of every version of the descriptor.
    let found = unsafe { desc_ptr.cast::<u32>().read() };
    if found != API_VERSION {
        return Err(PluginError::VersionMismatch { path: shown, found, expected: API_VERSION });
    }
    // SAFETY: same version, so the layout is ours.
    let desc: &PluginDescriptor = unsafe { &*desc_ptr };
    let text = |p: *const std::ffi::c_char| -> String {
        if p.is_null() {
            String::new()
        } else {
            // SAFETY: NUL-terminated static string by the ABI.
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    let kind = match desc.kind {
        kind::FILTER => PluginKind::Filter,
        kind::POLICY => PluginKind::Policy,
        kind::DRIVER => PluginKind::Driver,
        kind::PRIMITIVE => PluginKind::Primitive,
        k => return Err(load_err(format!("unknown plugin kind {k}"))),
    };
    if desc.vtable.is_null() {
        return Err(load_err("its descriptor has no vtable".into()));
    }
    let name = text(desc.name);
    if name.is_empty() {
        return Err(load_err("its descriptor has no name".into()));
    }
    Ok(ExternalLibrary {
        inner: Arc::new(Loaded {
            name,
            description: text(desc.description),
            kind,
            api_version: found,
            vtable: desc.vtable,
            _lib: lib,
        }),
    })
}

impl ExternalLibrary {
    /// The plugin's name.
    pub fn name(&self) -> &str {
        &self.inner.name
    }

    /// Its description.
    pub fn description(&self) -> &str {
        &self.inner.description
    }

    /// Its kind.
    pub fn kind(&self) -> PluginKind {
        self.inner.kind
    }

    /// The API version it reported.
    pub fn api_version(&self) -> u32 {
        self.inner.api_version
    }

    /// The descriptor's vtable, of the type its kind names.
    pub(super) fn vtable_ptr(&self) -> *const c_void {
        self.inner.vtable
    }

    fn filter_vtable(&self) -> &FilterVTable {
        // SAFETY: checked kind FILTER at load, so the vtable is a FilterVTable.
        unsafe { &*self.inner.vtable.cast::<FilterVTable>() }
    }

    fn policy_vtable(&self) -> &PolicyVTable {
        // SAFETY: checked kind POLICY at load.
        unsafe { &*self.inner.vtable.cast::<PolicyVTable>() }
    }
}

pub(super) fn read_error(
    f: unsafe extern "C" fn(*mut c_void, *mut u8, usize) -> usize,
    instance: *mut c_void,
) -> String {
    let mut buf = [0u8; 512];
    // SAFETY: buffer of the stated capacity.
    let n = unsafe { f(instance, buf.as_mut_ptr(), buf.len()) };
    String::from_utf8_lossy(&buf[..n.min(buf.len())]).into_owned()
}

pub(super) fn status_error(status: i32, msg: String) -> PluginError {
    if status == STATUS_PANIC { PluginError::Panicked(msg) } else { PluginError::failed(msg) }
}

fn create_instance(
    create: unsafe extern "C" fn(*const u8, usize, *mut *mut c_void) -> i32,
    last_error: unsafe extern "C" fn(*mut c_void, *mut u8, usize) -> usize,
    params: &Params,
) -> Result<*mut c_void, PluginError> {
    let json = params.to_json();
    let mut out: *mut c_void = std::ptr::null_mut();
    // SAFETY: valid buffer and out-pointer per the ABI.
    let status = unsafe { create(json.as_ptr(), json.len(), &mut out) };
    if status != STATUS_OK || out.is_null() {
        let msg = read_error(last_error, std::ptr::null_mut());
        return Err(match status_error(status, msg) {
            PluginError::Failed { context: m, source: None } => PluginError::Params(m),
            e => e,
        });
    }
    Ok(out)
}

impl FilterFactory for ExternalLibrary {
    fn name(&self) -> &str {
        &self.inner.name
    }
    fn description(&self) -> &str {
        &self.inner.description
    }
    fn params(&self) -> &[ParamSpec] {
        &[]
    }
    fn open_params(&self) -> bool {
        true
    }
    fn create(&self, params: &Params) -> Result<Box<dyn Filter>, PluginError> {
        let vt = self.filter_vtable();
        let instance = create_instance(vt.create, vt.last_error, params)?;
        Ok(Box::new(ExternalFilter { lib: self.inner.clone(), instance }))
    }
}

impl PolicyFactory for ExternalLibrary {
    fn name(&self) -> &str {
        &self.inner.name
    }
    fn description(&self) -> &str {
        &self.inner.description
    }
    fn params(&self) -> &[ParamSpec] {
        &[]
    }
    fn open_params(&self) -> bool {
        true
    }
    fn create(&self, params: &Params) -> Result<Box<dyn Policy>, PluginError> {
        let vt = self.policy_vtable();
        let instance = create_instance(vt.create, vt.last_error, params)?;
        Ok(Box::new(ExternalPolicy { lib: self.inner.clone(), instance }))
    }
}

struct ExternalFilter {
    lib: Arc<Loaded>,
    instance: *mut c_void,
}

// SAFETY: an instance is used by one thread at a time (the executor's), as the ABI requires.
unsafe impl Send for ExternalFilter {}

impl ExternalFilter {
    fn vt(&self) -> &FilterVTable {
        // SAFETY: created from a FILTER library.
        unsafe { &*self.lib.vtable.cast::<FilterVTable>() }
    }
}

impl Filter for ExternalFilter {
    fn reset(&mut self, initial: &Wrench) {
        let v: [f64; 6] = (*initial).into();
        // SAFETY: 6 readable values. A failing reset shows up at the next step.
        let _ = unsafe { (self.vt().reset)(self.instance, v.as_ptr()) };
    }

    fn step(&mut self, target: &Wrench) -> Result<Wrench, PluginError> {
        let t: [f64; 6] = (*target).into();
        let mut out = [0.0f64; 6];
        // SAFETY: 6 readable and 6 writable values.
        let status = unsafe { (self.vt().step)(self.instance, t.as_ptr(), out.as_mut_ptr()) };
        if status != STATUS_OK {
            return Err(status_error(status, read_error(self.vt().last_error, self.instance)));
        }
        Ok(Wrench::from(out))
    }
}

impl Drop for ExternalFilter {
    fn drop(&mut self) {
        // SAFETY: created by this library's `create`, destroyed once.
        unsafe { (self.vt().destroy)(self.instance) };
    }
}

struct ExternalPolicy {
    lib: Arc<Loaded>,
    instance: *mut c_void,
}

// SAFETY: see ExternalFilter.
unsafe impl Send for ExternalPolicy {}

impl ExternalPolicy {
    fn vt(&self) -> &PolicyVTable {
        // SAFETY: created from a POLICY library.
        unsafe { &*self.lib.vtable.cast::<PolicyVTable>() }
    }
}

impl Policy for ExternalPolicy {
    fn reset(&mut self, seed: u64) {
        // SAFETY: live instance.
        let _ = unsafe { (self.vt().reset)(self.instance, seed) };
    }

    fn act(&mut self, input: &PolicyInput) -> Result<PolicyOutput, PluginError> {
        let mut out = [0.0f32; 6];
        // SAFETY: 36 readable and 6 writable values.
        let status = unsafe { (self.vt().act)(self.instance, input.as_ptr(), out.as_mut_ptr()) };
        if status != STATUS_OK {
            return Err(status_error(status, read_error(self.vt().last_error, self.instance)));
        }
        Ok(out)
    }
}

impl Drop for ExternalPolicy {
    fn drop(&mut self) {
        // SAFETY: created by this library's `create`, destroyed once.
        unsafe { (self.vt().destroy)(self.instance) };
    }
}
