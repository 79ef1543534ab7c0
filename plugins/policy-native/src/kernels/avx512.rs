//! The AVX-512 kernels: the panel product of f32, f16 and bf16 weights (one kernel over the
//! load step), the bf16 dot-product variant, the int8 product (VNNI) and its quantiser.

use super::load::Load512;
use super::packed::{from_bf16, to_bf16};
use std::arch::x86_64::*;

/// `out = W x` for panels `p0..p1`, the weights loaded by `L`: four panels at a time, even and
/// odd columns in separate accumulators (summed at the end).
///
/// # Safety
/// AVX-512F available; `w` holds panels `p0..p1` of `k` (even) columns in `L`'s layout,
/// `x.len() >= k`, `out.len() >= (p1 - p0) * 16`.
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn panels<L: Load512>(
    w: &[L::Elem],
    k: usize,
    p0: usize,
    p1: usize,
    x: &[f32],
    out: &mut [f32],
) {
    let (wp, xp, op) = (w.as_ptr(), x.as_ptr(), out.as_mut_ptr());
    let stride = k * 16;
    let mut p = p0;
    // SAFETY (whole body): every offset stays inside the panels the caller vouched for.
    unsafe {
        while p + 4 <= p1 {
            let w0 = wp.add(p * stride);
            let (w1, w2, w3) = (w0.add(stride), w0.add(2 * stride), w0.add(3 * stride));
            let z = _mm512_setzero_ps();
            let (mut a0, mut a1, mut a2, mut a3, mut b0, mut b1, mut b2, mut b3) = (z, z, z, z, z, z, z, z);
            let mut j = 0;
            while j < k {
                let x0 = _mm512_set1_ps(*xp.add(j));
                let x1 = _mm512_set1_ps(*xp.add(j + 1));
                let o = j * 16;
                let (l0, h0) = L::pair(w0.add(o));
                let (l1, h1) = L::pair(w1.add(o));
                let (l2, h2) = L::pair(w2.add(o));
                let (l3, h3) = L::pair(w3.add(o));
                a0 = _mm512_fmadd_ps(l0, x0, a0);
                a1 = _mm512_fmadd_ps(l1, x0, a1);
                a2 = _mm512_fmadd_ps(l2, x0, a2);
                a3 = _mm512_fmadd_ps(l3, x0, a3);
                b0 = _mm512_fmadd_ps(h0, x1, b0);
                b1 = _mm512_fmadd_ps(h1, x1, b1);
                b2 = _mm512_fmadd_ps(h2, x1, b2);
                b3 = _mm512_fmadd_ps(h3, x1, b3);
                j += 2;
            }
            let o = op.add((p - p0) * 16);
            _mm512_storeu_ps(o, _mm512_add_ps(a0, b0));
            _mm512_storeu_ps(o.add(16), _mm512_add_ps(a1, b1));
            _mm512_storeu_ps(o.add(32), _mm512_add_ps(a2, b2));
            _mm512_storeu_ps(o.add(48), _mm512_add_ps(a3, b3));
            p += 4;
        }
        while p < p1 {
            let w0 = wp.add(p * stride);
            let z = _mm512_setzero_ps();
            let (mut a0, mut b0) = (z, z);
            let mut j = 0;
            while j < k {
                let (l0, h0) = L::pair(w0.add(j * 16));
                a0 = _mm512_fmadd_ps(l0, _mm512_set1_ps(*xp.add(j)), a0);
                b0 = _mm512_fmadd_ps(h0, _mm512_set1_ps(*xp.add(j + 1)), b0);
                j += 2;
            }
            _mm512_storeu_ps(op.add((p - p0) * 16), _mm512_add_ps(a0, b0));
            p += 1;
        }
    }
}

/// x as pairs of bf16 (RNE) in `hi` and the bf16 of the remainder in `lo`: lane q holds
/// columns 2q (low half) and 2q + 1 (high half).
///
/// # Safety
/// AVX-512F available (only for code generation; the body is plain Rust).
#[target_feature(enable = "avx512f,avx512bw")]
pub(super) unsafe fn split_bf16(x: &[f32], hi: &mut [u32], lo: &mut [u32]) {
    for ((xs, h), l) in x.chunks_exact(2).zip(hi.iter_mut()).zip(lo.iter_mut()) {
        let (h0, h1) = (to_bf16(xs[0]), to_bf16(xs[1]));
        let (l0, l1) = (to_bf16(xs[0] - from_bf16(h0)), to_bf16(xs[1] - from_bf16(h1)));
        *h = h0 as u32 | (h1 as u32) << 16;
        *l = l0 as u32 | (l1 as u32) << 16;
    }
}

/// # Safety
/// AVX-512F and AVX512-BF16 available; `w` in the bf16 pair layout holds panels `p0..p1`
/// of `k` columns, `hi.len() >= k / 2`, `lo.len() >= k / 2`, `out.len() >= (p1 - p0) * 16`.
#[target_feature(enable = "avx512f,avx512bf16")]
pub(super) unsafe fn bf16_dp(
    w: &[u16],
    k: usize,
    p0: usize,
    p1: usize,
    hi: &[u32],
    lo: &[u32],
    out: &mut [f32],
) {
    let (wp, hp, lp, op) = (w.as_ptr(), hi.as_ptr(), lo.as_ptr(), out.as_mut_ptr());
    let stride = k * 16;
    // SAFETY (whole body): every offset stays inside the panels the caller vouched for;
    // __m512i and __m512bh are both 64 plain bytes.
    unsafe {
        let bh = |v: __m512i| -> __m512bh { std::mem::transmute(v) };
        let ld = |p: *const u16| -> __m512bh { std::mem::transmute(_mm512_loadu_si512(p.cast())) };
        let mut p = p0;
        while p + 4 <= p1 {
            let w0 = wp.add(p * stride);
            let (w1, w2, w3) = (w0.add(stride), w0.add(2 * stride), w0.add(3 * stride));
            let z = _mm512_setzero_ps();
            let (mut a0, mut a1, mut a2, mut a3, mut b0, mut b1, mut b2, mut b3) = (z, z, z, z, z, z, z, z);
            for q in 0..k / 2 {
                let xh = bh(_mm512_set1_epi32(*hp.add(q) as i32));
                let xl = bh(_mm512_set1_epi32(*lp.add(q) as i32));
                let o = q * 32;
                let (v0, v1, v2, v3) = (ld(w0.add(o)), ld(w1.add(o)), ld(w2.add(o)), ld(w3.add(o)));
                a0 = _mm512_dpbf16_ps(a0, v0, xh);
                a1 = _mm512_dpbf16_ps(a1, v1, xh);
                a2 = _mm512_dpbf16_ps(a2, v2, xh);
                a3 = _mm512_dpbf16_ps(a3, v3, xh);
                b0 = _mm512_dpbf16_ps(b0, v0, xl);
                b1 = _mm512_dpbf16_ps(b1, v1, xl);
                b2 = _mm512_dpbf16_ps(b2, v2, xl);
                b3 = _mm512_dpbf16_ps(b3, v3, xl);
            }
            let o = op.add((p - p0) * 16);
            _mm512_storeu_ps(o, _mm512_add_ps(a0, b0));
            _mm512_storeu_ps(o.add(16), _mm512_add_ps(a1, b1));
            _mm512_storeu_ps(o.add(32), _mm512_add_ps(a2, b2));
            _mm512_storeu_ps(o.add(48), _mm512_add_ps(a3, b3));
            p += 4;
        }
        while p < p1 {
            let w0 = wp.add(p * stride);
            let z = _mm512_setzero_ps();
            let (mut a0, mut b0) = (z, z);
            for q in 0..k / 2 {
                let v = ld(w0.add(q * 32));
                a0 = _mm512_dpbf16_ps(a0, v, bh(_mm512_set1_epi32(*hp.add(q) as i32)));
                b0 = _mm512_dpbf16_ps(b0, v, bh(_mm512_set1_epi32(*lp.add(q) as i32)));
            }
            _mm512_storeu_ps(op.add((p - p0) * 16), _mm512_add_ps(a0, b0));
            p += 1;
        }
    }
}

/// As `portable::quantise`, 16 columns at a time.
///
/// # Safety
/// AVX-512F available, `x.len()` a multiple of 16, `hi` and `lo` at least `x.len() / 4`.
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn quantise(x: &[f32], hi: &mut [u32], lo: &mut [u32]) -> (f32, f32) {
    let n = x.len();
    let xp = x.as_ptr();
    // SAFETY (whole body): offsets below n (x) and n / 4 (hi, lo).
    unsafe {
        let (mut vmin, mut vmax) = (_mm512_set1_ps(f32::INFINITY), _mm512_set1_ps(f32::NEG_INFINITY));
        let mut i = 0;
        while i < n {
            let v = _mm512_loadu_ps(xp.add(i));
            vmin = _mm512_min_ps(vmin, v);
            vmax = _mm512_max_ps(vmax, v);
            i += 16;
        }
        let (mn, mx) = (_mm512_reduce_min_ps(vmin), _mm512_reduce_max_ps(vmax));
        let delta = if mx > mn { (mx - mn) / 65535.0 } else { 1.0 };
        let (vmn, inv, half) = (_mm512_set1_ps(mn), _mm512_set1_ps(1.0 / delta), _mm512_set1_ps(0.5));
        let (top, zero, byte) = (_mm512_set1_epi32(65535), _mm512_setzero_si512(), _mm512_set1_epi32(0xFF));
        let mut i = 0;
        while i < n {
            let v = _mm512_fmadd_ps(_mm512_sub_ps(_mm512_loadu_ps(xp.add(i)), vmn), inv, half);
            let q = _mm512_max_epi32(_mm512_min_epi32(_mm512_cvttps_epi32(v), top), zero);
            let h = _mm512_cvtepi32_epi8(_mm512_srli_epi32::<8>(q));
            let l = _mm512_cvtepi32_epi8(_mm512_and_si512(q, byte));
            _mm_storeu_si128(hi.as_mut_ptr().add(i / 4).cast(), h);
            _mm_storeu_si128(lo.as_mut_ptr().add(i / 4).cast(), l);
            i += 16;
        }
        (mn, delta)
    }
}

/// # Safety
/// AVX-512F and AVX512-VNNI available; `w` in the int8 layout holds panels `p0..p1` of `k`
/// (a multiple of 4) columns; `hi`, `lo` hold `k / 4` groups; `scale`, `rsum` every row;
/// `out.len() >= (p1 - p0) * 16`.
#[target_feature(enable = "avx512f,avx512vnni")]
pub(super) unsafe fn i8_vnni(
    w: &[u8],
    k: usize,
    p0: usize,
    p1: usize,
    hi: &[u32],
    lo: &[u32],
    scale: &[f32],
    rsum: &[f32],
    min: f32,
    delta: f32,
    out: &mut [f32],
) {
    let (wp, hp, lp, op) = (w.as_ptr(), hi.as_ptr(), lo.as_ptr(), out.as_mut_ptr());
    let stride = k * 16;
    let groups = k / 4;
    // SAFETY (whole body): every offset stays inside the panels the caller vouched for.
    unsafe {
        let fin = |ah: __m512i, al: __m512i, r: usize| -> __m512 {
            let v = _mm512_fmadd_ps(_mm512_cvtepi32_ps(ah), _mm512_set1_ps(256.0), _mm512_cvtepi32_ps(al));
            let v = _mm512_fmadd_ps(
                v,
                _mm512_set1_ps(delta),
                _mm512_mul_ps(_mm512_set1_ps(min), _mm512_loadu_ps(rsum.as_ptr().add(r))),
            );
            _mm512_mul_ps(v, _mm512_loadu_ps(scale.as_ptr().add(r)))
        };
        let ld = |p: *const u8| _mm512_loadu_si512(p.cast());
        let mut p = p0;
        while p + 4 <= p1 {
            let w0 = wp.add(p * stride);
            let (w1, w2, w3) = (w0.add(stride), w0.add(2 * stride), w0.add(3 * stride));
            let z = _mm512_setzero_si512();
            let (mut a0, mut a1, mut a2, mut a3, mut b0, mut b1, mut b2, mut b3) = (z, z, z, z, z, z, z, z);
            for g in 0..groups {
                let xh = _mm512_set1_epi32(*hp.add(g) as i32);
                let xl = _mm512_set1_epi32(*lp.add(g) as i32);
                let o = g * 64;
                let (v0, v1, v2, v3) = (ld(w0.add(o)), ld(w1.add(o)), ld(w2.add(o)), ld(w3.add(o)));
                a0 = _mm512_dpbusd_epi32(a0, xh, v0);
                a1 = _mm512_dpbusd_epi32(a1, xh, v1);
                a2 = _mm512_dpbusd_epi32(a2, xh, v2);
                a3 = _mm512_dpbusd_epi32(a3, xh, v3);
                b0 = _mm512_dpbusd_epi32(b0, xl, v0);
                b1 = _mm512_dpbusd_epi32(b1, xl, v1);
                b2 = _mm512_dpbusd_epi32(b2, xl, v2);
                b3 = _mm512_dpbusd_epi32(b3, xl, v3);
            }
            let o = op.add((p - p0) * 16);
            _mm512_storeu_ps(o, fin(a0, b0, p * 16));
            _mm512_storeu_ps(o.add(16), fin(a1, b1, p * 16 + 16));
            _mm512_storeu_ps(o.add(32), fin(a2, b2, p * 16 + 32));
            _mm512_storeu_ps(o.add(48), fin(a3, b3, p * 16 + 48));
            p += 4;
        }
        while p < p1 {
            let w0 = wp.add(p * stride);
            let z = _mm512_setzero_si512();
            let (mut a0, mut b0) = (z, z);
            for g in 0..groups {
                let v = ld(w0.add(g * 64));
                a0 = _mm512_dpbusd_epi32(a0, _mm512_set1_epi32(*hp.add(g) as i32), v);
                b0 = _mm512_dpbusd_epi32(b0, _mm512_set1_epi32(*lp.add(g) as i32), v);
            }
            _mm512_storeu_ps(op.add((p - p0) * 16), fin(a0, b0, p * 16));
            p += 1;
        }
    }
}
