//! 64-byte aligned buffers, and the shared activation buffers of the two-thread engine.

use std::cell::UnsafeCell;

#[repr(C, align(64))]
#[derive(Clone, Copy)]
struct Line([u8; 64]);

/// A zero-initialised, 64-byte aligned buffer of `T` (f32 or u16).
pub(crate) struct Aligned<T: Copy> {
    lines: Vec<Line>,
    len: usize,
    _t: std::marker::PhantomData<T>,
}

/// Element types an [`Aligned`] may hold: every bit pattern is valid.
pub(crate) trait Plain: Copy + Default {}
impl Plain for f32 {}
impl Plain for u16 {}
impl Plain for u32 {}
impl Plain for u8 {}

impl<T: Plain> Aligned<T> {
    pub(crate) fn zeros(len: usize) -> Self {
        let bytes = len * std::mem::size_of::<T>();
        Self { lines: vec![Line([0; 64]); bytes.div_ceil(64).max(1)], len, _t: std::marker::PhantomData }
    }

    pub(crate) fn as_slice(&self) -> &[T] {
        // SAFETY: the lines hold at least `len` values of T (size checked at allocation), are
        // aligned to 64 >= align_of::<T>(), and every bit pattern is a valid T (Plain).
        unsafe { std::slice::from_raw_parts(self.lines.as_ptr().cast::<T>(), self.len) }
    }

    pub(crate) fn as_mut_slice(&mut self) -> &mut [T] {
        // SAFETY: as in `as_slice`, with a unique borrow.
        unsafe { std::slice::from_raw_parts_mut(self.lines.as_mut_ptr().cast::<T>(), self.len) }
    }

    pub(crate) fn len(&self) -> usize {
        self.len
    }
}

/// An f32 buffer written by several threads at disjoint ranges and read whole after a barrier.
/// Callers uphold the discipline (see `engine.rs`): no range is written while another thread
/// reads or writes it.
pub(crate) struct SharedBuf {
    cell: UnsafeCell<Aligned<f32>>,
    ptr: *mut f32,
    len: usize,
}

// SAFETY: access is synchronised by the engine's barriers and start/done handshakes.
unsafe impl Sync for SharedBuf {}
// SAFETY: the buffer owns its memory; the raw pointer points into it.
unsafe impl Send for SharedBuf {}

impl SharedBuf {
    pub(crate) fn zeros(len: usize) -> Self {
        let cell = UnsafeCell::new(Aligned::<f32>::zeros(len));
        // SAFETY: no other reference exists yet.
        let ptr = unsafe { (*cell.get()).as_mut_slice().as_mut_ptr() };
        Self { cell, ptr, len }
    }

    /// The whole buffer, read-only.
    ///
    /// # Safety
    /// No thread may write any part of it while the returned slice is alive.
    pub(crate) unsafe fn read(&self) -> &[f32] {
        let _ = &self.cell;
        // SAFETY: the caller guarantees no concurrent writer.
        unsafe { std::slice::from_raw_parts(self.ptr, self.len) }
    }

    /// `range` of the buffer, writable.
    ///
    /// # Safety
    /// No other thread may read or write `range` while the returned slice is alive, and
    /// `range` must lie within the buffer.
    #[allow(clippy::mut_from_ref)]
    pub(crate) unsafe fn write(&self, start: usize, end: usize) -> &mut [f32] {
        debug_assert!(start <= end && end <= self.len);
        // SAFETY: the caller guarantees exclusive access to the range and that it is in bounds.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(start), end - start) }
    }
}
