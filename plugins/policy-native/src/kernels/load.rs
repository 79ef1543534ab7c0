//! The load step of the AVX-512 panel product: two adjacent columns of a panel (16 rows each)
//! as f32 vectors, from the weights as packed in each precision.

use std::arch::x86_64::*;

/// How one precision's weights load.
pub(super) trait Load512 {
    /// The stored element.
    type Elem;

    /// Columns `j` and `j + 1` of a panel, `p` pointing at column `j` (element offset `j * 16`
    /// from the panel's start, in every layout).
    ///
    /// # Safety
    /// AVX-512F available; `p` valid for 32 elements.
    unsafe fn pair(p: *const Self::Elem) -> (__m512, __m512);
}

/// f32 weights: two 16-lane loads.
pub(super) struct F32;

impl Load512 for F32 {
    type Elem = f32;

    // Inlined into the `#[target_feature]` kernel, where the intrinsics inline in turn.
    #[inline(always)]
    unsafe fn pair(p: *const f32) -> (__m512, __m512) {
        // SAFETY: the caller vouches for AVX-512F and 32 readable elements.
        unsafe { (_mm512_loadu_ps(p), _mm512_loadu_ps(p.add(16))) }
    }
}

/// IEEE half weights in the f32 layout: two 16-lane loads widened by `vcvtph2ps`.
pub(super) struct F16;

impl Load512 for F16 {
    type Elem = u16;

    #[inline(always)]
    unsafe fn pair(p: *const u16) -> (__m512, __m512) {
        // SAFETY: as for `F32`.
        unsafe {
            (
                _mm512_cvtph_ps(_mm256_loadu_si256(p.cast())),
                _mm512_cvtph_ps(_mm256_loadu_si256(p.add(16).cast())),
            )
        }
    }
}

/// bf16 weights in the pair layout: one 32-bit lane holds column `j` in its low half and `j + 1`
/// in its high half, so one load, a shift and a mask give both.
pub(super) struct Bf16Pair;

impl Load512 for Bf16Pair {
    type Elem = u16;

    #[inline(always)]
    unsafe fn pair(p: *const u16) -> (__m512, __m512) {
        // SAFETY: as for `F32`.
        unsafe {
            let v = _mm512_loadu_si512(p.cast());
            (
                _mm512_castsi512_ps(_mm512_slli_epi32::<16>(v)),
                _mm512_castsi512_ps(_mm512_and_si512(v, _mm512_set1_epi32(0xFFFF_0000u32 as i32))),
            )
        }
    }
}
