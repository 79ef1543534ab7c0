//! Glue behind [`crate::export_filter!`] and [`crate::export_policy!`]: generic `extern "C"`
//! functions that catch panics and keep the last error message.

use crate::{ExportFilter, ExportPolicy, FilterVTable, PolicyVTable, STATUS_ERROR, STATUS_OK, STATUS_PANIC};
use std::any::Any;
use std::cell::RefCell;
use std::ffi::c_void;
use std::panic::{AssertUnwindSafe, catch_unwind};

thread_local! {
    static LIBRARY_ERROR: RefCell<String> = const { RefCell::new(String::new()) };
}

/// One plugin object plus its last error.
pub struct Instance<T> {
    pub(crate) inner: T,
    pub(crate) last_error: String,
}

pub(crate) fn panic_message(payload: &(dyn Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        format!("plugin panicked: {s}")
    } else if let Some(s) = payload.downcast_ref::<String>() {
        format!("plugin panicked: {s}")
    } else {
        "plugin panicked".to_string()
    }
}

pub(crate) fn set_library_error(msg: String) {
    LIBRARY_ERROR.with(|e| *e.borrow_mut() = msg);
}

/// # Safety
/// `params` must point at `len` readable bytes; `out` must be writable.
unsafe fn create<T, F>(params: *const u8, len: usize, out: *mut *mut c_void, make: F) -> i32
where
    F: FnOnce(&str) -> Result<T, String>,
{
    // SAFETY: the host passes a valid (params, len) pair.
    let bytes = unsafe { std::slice::from_raw_parts(params, len) };
    let Ok(text) = std::str::from_utf8(bytes) else {
        set_library_error("parameters are not UTF-8".into());
        return STATUS_ERROR;
    };
    // SAFETY: `out` is writable by this function's contract.
    unsafe { emplace(out, || make(text)) }
}

/// Makes an instance with `make`, its panics caught, and on success boxes it into `*out`; an
/// error or a panic becomes the library's last error and the matching status. Every kind's
/// `create` ends here.
///
/// # Safety
/// `out` must be writable.
pub(crate) unsafe fn emplace<T>(out: *mut *mut c_void, make: impl FnOnce() -> Result<T, String>) -> i32 {
    match catch_unwind(AssertUnwindSafe(make)) {
        Ok(Ok(inner)) => {
            let boxed = Box::new(Instance { inner, last_error: String::new() });
            // SAFETY: `out` is writable by contract.
            unsafe { *out = Box::into_raw(boxed).cast() };
            STATUS_OK
        }
        Ok(Err(msg)) => {
            set_library_error(msg);
            STATUS_ERROR
        }
        Err(p) => {
            set_library_error(panic_message(p.as_ref()));
            STATUS_PANIC
        }
    }
}

/// Runs `f` on the instance, turning an error or a panic into a status code.
///
/// # Safety
/// `instance` must come from this library's `create` for the same `T`.
pub(crate) unsafe fn with_instance<T>(
    instance: *mut c_void,
    f: impl FnOnce(&mut T) -> Result<(), String>,
) -> i32 {
    // SAFETY: by contract the pointer is a live `Instance<T>`.
    let inst = unsafe { &mut *instance.cast::<Instance<T>>() };
    match catch_unwind(AssertUnwindSafe(|| f(&mut inst.inner))) {
        Ok(Ok(())) => STATUS_OK,
        Ok(Err(msg)) => {
            inst.last_error = msg;
            STATUS_ERROR
        }
        Err(p) => {
            inst.last_error = panic_message(p.as_ref());
            STATUS_PANIC
        }
    }
}

pub(crate) unsafe extern "C" fn destroy<T>(instance: *mut c_void) {
    if !instance.is_null() {
        // SAFETY: created by `Box::into_raw` in `create`; destroyed once by the host.
        let boxed = unsafe { Box::from_raw(instance.cast::<Instance<T>>()) };
        let _ = catch_unwind(AssertUnwindSafe(move || drop(boxed)));
    }
}

pub(crate) unsafe extern "C" fn last_error<T>(instance: *mut c_void, buf: *mut u8, cap: usize) -> usize {
    let copy = |msg: &str| {
        let n = msg.len().min(cap);
        if n > 0 {
            // SAFETY: the host provides `cap` writable bytes at `buf`.
            unsafe { std::ptr::copy_nonoverlapping(msg.as_ptr(), buf, n) };
        }
        msg.len()
    };
    if instance.is_null() {
        LIBRARY_ERROR.with(|e| copy(&e.borrow()))
    } else {
        // SAFETY: a live instance of this library.
        let inst = unsafe { &*instance.cast::<Instance<T>>() };
        copy(&inst.last_error)
    }
}

unsafe extern "C" fn filter_create<T: ExportFilter>(
    params: *const u8,
    len: usize,
    out: *mut *mut c_void,
) -> i32 {
    // SAFETY: forwarded host contract.
    unsafe { create(params, len, out, T::create) }
}

unsafe extern "C" fn filter_reset<T: ExportFilter>(instance: *mut c_void, initial: *const f64) -> i32 {
    // SAFETY: the host passes 6 readable values.
    let initial = unsafe { &*initial.cast::<[f64; 6]>() };
    // SAFETY: forwarded host contract.
    unsafe {
        with_instance::<T>(instance, |f| {
            f.reset(initial);
            Ok(())
        })
    }
}

unsafe extern "C" fn filter_step<T: ExportFilter>(
    instance: *mut c_void,
    target: *const f64,
    out: *mut f64,
) -> i32 {
    // SAFETY: the host passes 6 readable and 6 writable values.
    let (target, out) = unsafe { (&*target.cast::<[f64; 6]>(), &mut *out.cast::<[f64; 6]>()) };
    // SAFETY: forwarded host contract.
    unsafe {
        with_instance::<T>(instance, |f| {
            *out = f.step(target);
            Ok(())
        })
    }
}

unsafe extern "C" fn policy_create<T: ExportPolicy>(
    params: *const u8,
    len: usize,
    out: *mut *mut c_void,
) -> i32 {
    // SAFETY: forwarded host contract.
    unsafe { create(params, len, out, T::create) }
}

unsafe extern "C" fn policy_reset<T: ExportPolicy>(instance: *mut c_void, seed: u64) -> i32 {
    // SAFETY: forwarded host contract.
    unsafe {
        with_instance::<T>(instance, |p| {
            p.reset(seed);
            Ok(())
        })
    }
}

unsafe extern "C" fn policy_act<T: ExportPolicy>(
    instance: *mut c_void,
    input: *const f32,
    out: *mut f32,
) -> i32 {
    // SAFETY: the host passes 36 readable and 6 writable values.
    let (input, out) = unsafe { (&*input.cast::<[f32; 36]>(), &mut *out.cast::<[f32; 6]>()) };
    // SAFETY: forwarded host contract.
    unsafe {
        with_instance::<T>(instance, |p| {
            *out = p.act(input)?;
            Ok(())
        })
    }
}

/// The vtable for filter type `T`.
pub const fn filter_vtable<T: ExportFilter>() -> FilterVTable {
    FilterVTable {
        create: filter_create::<T>,
        reset: filter_reset::<T>,
        step: filter_step::<T>,
        destroy: destroy::<T>,
        last_error: last_error::<T>,
    }
}

/// The vtable for policy type `T`.
pub const fn policy_vtable<T: ExportPolicy>() -> PolicyVTable {
    PolicyVTable {
        create: policy_create::<T>,
        reset: policy_reset::<T>,
        act: policy_act::<T>,
        destroy: destroy::<T>,
        last_error: last_error::<T>,
    }
}

/// Exports `$ty` (an [`ExportFilter`]) as this library's plugin.
///
/// `export_filter!(MyFilter, "name", "description");` An optional fourth argument overrides the
/// API version written into the descriptor (only useful to test the host's refusal).
#[macro_export]
macro_rules! export_filter {
    ($ty:ty, $name:literal, $desc:literal) => {
        $crate::export_filter!($ty, $name, $desc, $crate::API_VERSION);
    };
    ($ty:ty, $name:literal, $desc:literal, $version:expr) => {
        static __TACDIFF_VTABLE: $crate::FilterVTable = $crate::export::filter_vtable::<$ty>();
        $crate::__descriptor!($crate::kind::FILTER, $name, $desc, $version);
    };
}

/// Exports `$ty` (an [`ExportPolicy`]) as this library's plugin. Arguments as [`export_filter!`].
#[macro_export]
macro_rules! export_policy {
    ($ty:ty, $name:literal, $desc:literal) => {
        $crate::export_policy!($ty, $name, $desc, $crate::API_VERSION);
    };
    ($ty:ty, $name:literal, $desc:literal, $version:expr) => {
        static __TACDIFF_VTABLE: $crate::PolicyVTable = $crate::export::policy_vtable::<$ty>();
        $crate::__descriptor!($crate::kind::POLICY, $name, $desc, $version);
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __descriptor {
    ($kind:expr, $name:literal, $desc:literal, $version:expr) => {
        static __TACDIFF_DESCRIPTOR: $crate::PluginDescriptor = $crate::PluginDescriptor {
            api_version: $version,
            kind: $kind,
            name: concat!($name, "\0").as_ptr().cast(),
            description: concat!($desc, "\0").as_ptr().cast(),
            vtable: (&raw const __TACDIFF_VTABLE).cast(),
        };

        /// The plugin's entry point, looked up by the tacdiff host.
        #[unsafe(no_mangle)]
        pub extern "C" fn tacdiff_plugin_entry() -> *const $crate::PluginDescriptor {
            &raw const __TACDIFF_DESCRIPTOR
        }
    };
}
