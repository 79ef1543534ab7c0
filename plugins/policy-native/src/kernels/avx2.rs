//! The AVX2 + FMA panel products (f32 two panels at a time; f16 and bf16 one).

use std::arch::x86_64::*;

/// # Safety
/// AVX2, FMA and F16C available; otherwise as [`product_f32`], with `w` holding f16 bits in the f32 layout.
#[target_feature(enable = "avx2,fma,f16c")]
pub(super) unsafe fn product_f16(w: &[u16], k: usize, p0: usize, p1: usize, x: &[f32], out: &mut [f32]) {
    let (wp, xp, op) = (w.as_ptr(), x.as_ptr(), out.as_mut_ptr());
    let stride = k * 16;
    // SAFETY (whole body): every offset stays inside the panels the caller vouched for.
    unsafe {
        let ld = |p: *const u16| _mm256_cvtph_ps(_mm_loadu_si128(p.cast()));
        for p in p0..p1 {
            let w0 = wp.add(p * stride);
            let z = _mm256_setzero_ps();
            let (mut a0, mut a1) = (z, z);
            for j in 0..k {
                let x0 = _mm256_set1_ps(*xp.add(j));
                a0 = _mm256_fmadd_ps(ld(w0.add(j * 16)), x0, a0);
                a1 = _mm256_fmadd_ps(ld(w0.add(j * 16 + 8)), x0, a1);
            }
            let o = op.add((p - p0) * 16);
            _mm256_storeu_ps(o, a0);
            _mm256_storeu_ps(o.add(8), a1);
        }
    }
}

/// # Safety
/// AVX2 and FMA available; `w` holds panels `p0..p1` of `k` (even) columns, `x.len() >= k`,
/// `out.len() >= (p1 - p0) * 16`.
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn product_f32(w: &[f32], k: usize, p0: usize, p1: usize, x: &[f32], out: &mut [f32]) {
    let (wp, xp, op) = (w.as_ptr(), x.as_ptr(), out.as_mut_ptr());
    let stride = k * 16;
    // SAFETY (whole body): every offset stays inside the panels the caller vouched for.
    unsafe {
        let mut p = p0;
        while p + 2 <= p1 {
            let w0 = wp.add(p * stride);
            let w1 = w0.add(stride);
            let z = _mm256_setzero_ps();
            let (mut a0, mut a1, mut a2, mut a3, mut b0, mut b1, mut b2, mut b3) = (z, z, z, z, z, z, z, z);
            let mut j = 0;
            while j < k {
                let x0 = _mm256_set1_ps(*xp.add(j));
                let x1 = _mm256_set1_ps(*xp.add(j + 1));
                let o = j * 16;
                a0 = _mm256_fmadd_ps(_mm256_loadu_ps(w0.add(o)), x0, a0);
                a1 = _mm256_fmadd_ps(_mm256_loadu_ps(w0.add(o + 8)), x0, a1);
                a2 = _mm256_fmadd_ps(_mm256_loadu_ps(w1.add(o)), x0, a2);
                a3 = _mm256_fmadd_ps(_mm256_loadu_ps(w1.add(o + 8)), x0, a3);
                b0 = _mm256_fmadd_ps(_mm256_loadu_ps(w0.add(o + 16)), x1, b0);
                b1 = _mm256_fmadd_ps(_mm256_loadu_ps(w0.add(o + 24)), x1, b1);
                b2 = _mm256_fmadd_ps(_mm256_loadu_ps(w1.add(o + 16)), x1, b2);
                b3 = _mm256_fmadd_ps(_mm256_loadu_ps(w1.add(o + 24)), x1, b3);
                j += 2;
            }
            let o = op.add((p - p0) * 16);
            _mm256_storeu_ps(o, _mm256_add_ps(a0, b0));
            _mm256_storeu_ps(o.add(8), _mm256_add_ps(a1, b1));
            _mm256_storeu_ps(o.add(16), _mm256_add_ps(a2, b2));
            _mm256_storeu_ps(o.add(24), _mm256_add_ps(a3, b3));
            p += 2;
        }
        while p < p1 {
            let w0 = wp.add(p * stride);
            let z = _mm256_setzero_ps();
            let (mut a0, mut a1, mut b0, mut b1) = (z, z, z, z);
            let mut j = 0;
            while j < k {
                let x0 = _mm256_set1_ps(*xp.add(j));
                let x1 = _mm256_set1_ps(*xp.add(j + 1));
                let o = j * 16;
                a0 = _mm256_fmadd_ps(_mm256_loadu_ps(w0.add(o)), x0, a0);
                a1 = _mm256_fmadd_ps(_mm256_loadu_ps(w0.add(o + 8)), x0, a1);
                b0 = _mm256_fmadd_ps(_mm256_loadu_ps(w0.add(o + 16)), x1, b0);
                b1 = _mm256_fmadd_ps(_mm256_loadu_ps(w0.add(o + 24)), x1, b1);
                j += 2;
            }
            let o = op.add((p - p0) * 16);
            _mm256_storeu_ps(o, _mm256_add_ps(a0, b0));
            _mm256_storeu_ps(o.add(8), _mm256_add_ps(a1, b1));
            p += 1;
        }
    }
}

/// # Safety
/// As [`product_f32`], with `w` in the bf16 pair layout.
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn product_bf16(w: &[u16], k: usize, p0: usize, p1: usize, x: &[f32], out: &mut [f32]) {
    let (wp, xp, op) = (w.as_ptr(), x.as_ptr(), out.as_mut_ptr());
    let stride = k * 16;
    let mask = _mm256_set1_epi32(0xFFFF_0000u32 as i32);
    // SAFETY (whole body): every offset stays inside the panels the caller vouched for.
    unsafe {
        let ld = |p: *const u16| -> (__m256, __m256) {
            let v = _mm256_loadu_si256(p.cast());
            (_mm256_castsi256_ps(_mm256_slli_epi32::<16>(v)), _mm256_castsi256_ps(_mm256_and_si256(v, mask)))
        };
        for p in p0..p1 {
            let w0 = wp.add(p * stride);
            let z = _mm256_setzero_ps();
            let (mut a0, mut a1, mut b0, mut b1) = (z, z, z, z);
            let mut j = 0;
            while j < k {
                let x0 = _mm256_set1_ps(*xp.add(j));
                let x1 = _mm256_set1_ps(*xp.add(j + 1));
                let o = j * 16;
                let (l0, h0) = ld(w0.add(o));
                let (l1, h1) = ld(w0.add(o + 16));
                a0 = _mm256_fmadd_ps(l0, x0, a0);
                a1 = _mm256_fmadd_ps(l1, x0, a1);
                b0 = _mm256_fmadd_ps(h0, x1, b0);
                b1 = _mm256_fmadd_ps(h1, x1, b1);
                j += 2;
            }
            let o = op.add((p - p0) * 16);
            _mm256_storeu_ps(o, _mm256_add_ps(a0, b0));
            _mm256_storeu_ps(o.add(8), _mm256_add_ps(a1, b1));
        }
    }
}
