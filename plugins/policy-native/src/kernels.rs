//! The compute kernels: a panel-packed matrix-vector product in f32 or bf16 (f32 accumulation),
//! and the elementwise epilogues (bias, folded BatchNorm, exact GELU, residual).
//!
//! Matrices are packed in panels of 16 rows. f32: panel p, column j, row lane l at
//! `(p * K + j) * 16 + l`. bf16: columns in pairs, panel p, pair q, lane l, half h at
//! `((p * K/2 + q) * 16 + l) * 2 + h`, so that one 32-bit lane holds columns 2q (low half) and
//! 2q+1 (high half) of one row: a shift and a mask turn them into two f32 vectors.
//!
//! Each kernel exists for AVX-512F, AVX2+FMA (std::arch intrinsics, chosen at run time by
//! `is_x86_feature_detected!`) and portable Rust.

#![allow(clippy::too_many_arguments)]

use crate::buf::Aligned;

/// Instruction set the kernels run on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// AVX-512F with AVX512-BF16 dot products: bf16 matrices use `vdpbf16ps` on activations
    /// split into a high and a low bf16 part (about 16 significant bits), f32 matrices as
    /// [`Isa::Avx512`].
    Avx512Bf16,
    /// AVX-512F (+FMA).
    Avx512,
    /// AVX2 + FMA.
    Avx2,
    /// Plain Rust (what the compiler's baseline target allows).
    Portable,
}

impl Isa {
    /// The best instruction set of this CPU.
    pub fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512bw")
                && std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // Not Avx512Bf16: on the Xeon this was measured on, vdpbf16ps ran at half the
                // speed of widening bf16 to f32 and FMA (see the benchmark's `bf16dp` row).
                return Self::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                return Self::Avx2;
            }
        }
        Self::Portable
    }

    /// Whether this CPU can run `self`.
    pub fn available(self) -> bool {
        match self {
            Self::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Self::Avx512Bf16 => {
                Self::detect() == Self::Avx512 && std::arch::is_x86_feature_detected!("avx512bf16")
            }
            other => {
                let rank = |i: Self| match i {
                    Self::Avx512Bf16 => 3,
                    Self::Avx512 => 2,
                    Self::Avx2 => 1,
                    Self::Portable => 0,
                };
                rank(other) <= rank(Self::detect())
            }
        }
    }

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Avx512Bf16 => "avx512bf16",
            Self::Avx512 => "avx512",
            Self::Avx2 => "avx2",
            Self::Portable => "portable",
        }
    }
}

/// Weight precision of the large matrices.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Precision {
    /// f32 weights.
    F32,
    /// bf16 weights (round to nearest even), f32 activations and accumulation.
    Bf16,
    /// IEEE half-precision weights (10-bit mantissa: 8x finer than bf16), widened to f32 by
    /// `vcvtph2ps`, f32 accumulation.
    F16,
    /// int8 weights (symmetric, one scale per row), activations quantised per product to 16
    /// bits (affine, split into two bytes), exact i32 accumulation (AVX512-VNNI `vpdpbusd`).
    Int8,
}

impl Precision {
    /// Parses `f32` or `bf16`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "f32" => Some(Self::F32),
            "bf16" => Some(Self::Bf16),
            "int8" => Some(Self::Int8),
            "f16" => Some(Self::F16),
            _ => None,
        }
    }

    /// Name.
    pub fn name(self) -> &'static str {
        match self {
            Self::F32 => "f32",
            Self::Bf16 => "bf16",
            Self::Int8 => "int8",
            Self::F16 => "f16",
        }
    }
}

/// f32 to bf16 bits, round to nearest even (inputs are finite).
pub(crate) fn to_bf16(v: f32) -> u16 {
    let b = v.to_bits();
    let r = b.wrapping_add(0x7FFF + ((b >> 16) & 1));
    (r >> 16) as u16
}

pub(crate) fn from_bf16(h: u16) -> f32 {
    f32::from_bits((h as u32) << 16)
}

enum Data {
    F32(Aligned<f32>),
    /// f16 bits in the f32 layout.
    F16(Aligned<u16>),
    Bf16(Aligned<u16>),
    /// Weights as i8 bits, the scale of each row and the sum of each row's int8 weights.
    I8(Aligned<u8>, Vec<f32>, Vec<f32>),
}

/// A matrix packed in 16-row panels.
pub(crate) struct Packed {
    /// Panels (rows padded to 16).
    pub panels: usize,
    /// Columns, padded to an even number (the input vector must be this long, zero-padded).
    pub cols: usize,
    data: Data,
}

impl Packed {
    /// Packs `rows x cols` given by `get(r, c)`; `cols_pad` (>= cols, even) columns and rows
    /// padded to 16 are zero.
    pub fn new(
        rows: usize,
        cols: usize,
        cols_pad: usize,
        prec: Precision,
        get: impl Fn(usize, usize) -> f32,
    ) -> Self {
        let multiple = if prec == Precision::Int8 { 4 } else { 2 };
        let cols_pad = cols_pad.max(cols).next_multiple_of(multiple);
        let panels = rows.div_ceil(16);
        let val = |r: usize, c: usize| if r < rows && c < cols { get(r, c) } else { 0.0 };
        let data = match prec {
            Precision::F32 => {
                let mut a = Aligned::<f32>::zeros(panels * cols_pad * 16);
                let s = a.as_mut_slice();
                for p in 0..panels {
                    for j in 0..cols_pad {
                        for l in 0..16 {
                            s[(p * cols_pad + j) * 16 + l] = val(p * 16 + l, j);
                        }
                    }
                }
                Data::F32(a)
            }
            Precision::F16 => {
                let mut a = Aligned::<u16>::zeros(panels * cols_pad * 16);
                let s = a.as_mut_slice();
                for p in 0..panels {
                    for j in 0..cols_pad {
                        for l in 0..16 {
                            s[(p * cols_pad + j) * 16 + l] =
                                half::f16::from_f32(val(p * 16 + l, j)).to_bits();
                        }
                    }
                }
                Data::F16(a)
            }
            Precision::Bf16 => {
                let mut a = Aligned::<u16>::zeros(panels * cols_pad * 16);
                let s = a.as_mut_slice();
                for p in 0..panels {
                    for q in 0..cols_pad / 2 {
                        for l in 0..16 {
                            let i = ((p * cols_pad / 2 + q) * 16 + l) * 2;
                            s[i] = to_bf16(val(p * 16 + l, 2 * q));
                            s[i + 1] = to_bf16(val(p * 16 + l, 2 * q + 1));
                        }
                    }
                }
                Data::Bf16(a)
            }
            Precision::Int8 => {
                let mut a = Aligned::<u8>::zeros(panels * cols_pad * 16);
                let mut scale = vec![0.0f32; panels * 16];
                let mut rsum = vec![0.0f32; panels * 16];
                let s = a.as_mut_slice();
                for r in 0..panels * 16 {
                    let m = (0..cols_pad).fold(0.0f32, |m, j| m.max(val(r, j).abs()));
                    let sc = if m > 0.0 { m / 127.0 } else { 1.0 };
                    scale[r] = sc;
                    let (p, l) = (r / 16, r % 16);
                    let mut sum = 0i64;
                    for j in 0..cols_pad {
                        let q = (val(r, j) / sc).round().clamp(-127.0, 127.0) as i8;
                        sum += q as i64;
                        s[((p * cols_pad / 4 + j / 4) * 16 + l) * 4 + j % 4] = q as u8;
                    }
                    rsum[r] = sum as f32;
                }
                Data::I8(a, scale, rsum)
            }
        };
        Self { panels, cols: cols_pad, data }
    }

    /// Bytes of weight data.
    pub fn bytes(&self) -> usize {
        match &self.data {
            Data::F32(a) => a.len() * 4,
            Data::Bf16(a) | Data::F16(a) => a.len() * 2,
            Data::I8(a, s, r) => a.len() + (s.len() + r.len()) * 4,
        }
    }
}

/// `out[(p - p0) * 16 + l] = sum_j W[p * 16 + l, j] x[j]` for panels `p0..p1`. `scratch`
/// (at least `m.cols` values) holds the bf16 split of x on [`Isa::Avx512Bf16`] and the
/// quantised x of int8 matrices.
/// Does nothing if the slices are too short (an internal invariant, checked to stay sound).
pub(crate) fn gemv(
    isa: Isa,
    m: &Packed,
    p0: usize,
    p1: usize,
    x: &[f32],
    out: &mut [f32],
    scratch: &mut [u32],
) {
    if p1 > m.panels || p0 > p1 || x.len() < m.cols || out.len() < (p1 - p0) * 16 || scratch.len() < m.cols {
        debug_assert!(false, "gemv called with inconsistent sizes");
        return;
    }
    let k = m.cols;
    if let Data::I8(w, scale, rsum) = &m.data {
        let (hi, lo) = scratch[..k / 2].split_at_mut(k / 4);
        let (min, delta) = quantise_u16(isa, &x[..k], hi, lo);
        #[cfg(target_arch = "x86_64")]
        if matches!(isa, Isa::Avx512 | Isa::Avx512Bf16) && std::arch::is_x86_feature_detected!("avx512vnni") {
            // SAFETY: features detected at run time; sizes checked above.
            unsafe { x86::i8_vnni(w.as_slice(), k, p0, p1, hi, lo, scale, rsum, min, delta, out) };
            return;
        }
        i8_portable(w.as_slice(), k, p0, p1, hi, lo, scale, rsum, min, delta, out);
        return;
    }
    match (&m.data, isa) {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the ISA was detected at run time; sizes were checked above.
        (Data::F32(w), Isa::Avx512 | Isa::Avx512Bf16) => unsafe {
            x86::f32_avx512(w.as_slice(), k, p0, p1, x, out)
        },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        (Data::Bf16(w), Isa::Avx512Bf16) => unsafe {
            let (hi, lo) = scratch[..k].split_at_mut(k / 2);
            x86::split_bf16(&x[..k], hi, lo);
            x86::bf16_dp_avx512(w.as_slice(), k, p0, p1, hi, lo, out)
        },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        (Data::Bf16(w), Isa::Avx512) => unsafe { x86::bf16_avx512(w.as_slice(), k, p0, p1, x, out) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        (Data::F32(w), Isa::Avx2) => unsafe { x86::f32_avx2(w.as_slice(), k, p0, p1, x, out) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        (Data::Bf16(w), Isa::Avx2) => unsafe { x86::bf16_avx2(w.as_slice(), k, p0, p1, x, out) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        (Data::F16(w), Isa::Avx512 | Isa::Avx512Bf16) => unsafe {
            x86::f16_avx512(w.as_slice(), k, p0, p1, x, out)
        },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above (F16C comes with every AVX2 CPU this selects; checked anyway).
        (Data::F16(w), Isa::Avx2) if std::arch::is_x86_feature_detected!("f16c") => unsafe {
            x86::f16_avx2(w.as_slice(), k, p0, p1, x, out)
        },
        (Data::F16(w), _) => f16_portable(w.as_slice(), k, p0, p1, x, out),
        (Data::F32(w), _) => f32_portable(w.as_slice(), k, p0, p1, x, out),
        (Data::Bf16(w), _) => bf16_portable(w.as_slice(), k, p0, p1, x, out),
        (Data::I8(..), _) => {}
    }
}

/// Quantises x to 16 bits, `x ~ min + delta q`, and stores the high and low bytes of q, four
/// columns per u32. Returns (min, delta).
#[inline(always)]
fn quantise_body(x: &[f32], hi: &mut [u32], lo: &mut [u32]) -> (f32, f32) {
    let (mut mn, mut mx) = (f32::INFINITY, f32::NEG_INFINITY);
    for v in x {
        mn = mn.min(*v);
        mx = mx.max(*v);
    }
    let delta = if mx > mn { (mx - mn) / 65535.0 } else { 1.0 };
    let inv = 1.0 / delta;
    for ((xs, h), l) in x.chunks_exact(4).zip(hi.iter_mut()).zip(lo.iter_mut()) {
        let (mut hv, mut lv) = (0u32, 0u32);
        for (b, v) in xs.iter().enumerate() {
            let q = ((v - mn) * inv + 0.5).clamp(0.0, 65535.0) as u32;
            hv |= (q >> 8) << (8 * b);
            lv |= (q & 0xFF) << (8 * b);
        }
        *h = hv;
        *l = lv;
    }
    (mn, delta)
}

fn quantise_u16(isa: Isa, x: &[f32], hi: &mut [u32], lo: &mut [u32]) -> (f32, f32) {
    #[cfg(target_arch = "x86_64")]
    if matches!(isa, Isa::Avx512 | Isa::Avx512Bf16)
        && x.len().is_multiple_of(16)
        && hi.len() >= x.len() / 4
        && lo.len() >= x.len() / 4
    {
        // SAFETY: the ISA was detected at run time; sizes checked just above.
        return unsafe { x86::quantise_avx512(x, hi, lo) };
    }
    let _ = isa;
    quantise_body(x, hi, lo)
}

fn i8_portable(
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
    for (p, o) in (p0..p1).zip(out.chunks_exact_mut(16)) {
        let mut ah = [0i32; 16];
        let mut al = [0i32; 16];
        for (g, grp) in w[p * k * 16..(p + 1) * k * 16].chunks_exact(64).enumerate() {
            for l in 0..16 {
                for b in 0..4 {
                    let wv = grp[l * 4 + b] as i8 as i32;
                    ah[l] += wv * ((hi[g] >> (8 * b)) & 0xFF) as i32;
                    al[l] += wv * ((lo[g] >> (8 * b)) & 0xFF) as i32;
                }
            }
        }
        for l in 0..16 {
            let r = p * 16 + l;
            o[l] = scale[r] * ((ah[l] as f32 * 256.0 + al[l] as f32) * delta + min * rsum[r]);
        }
    }
}

fn f32_portable(w: &[f32], k: usize, p0: usize, p1: usize, x: &[f32], out: &mut [f32]) {
    for (p, o) in (p0..p1).zip(out.chunks_exact_mut(16)) {
        let mut acc = [0.0f32; 16];
        for (col, xj) in w[p * k * 16..(p + 1) * k * 16].chunks_exact(16).zip(x) {
            for l in 0..16 {
                acc[l] += col[l] * xj;
            }
        }
        o.copy_from_slice(&acc);
    }
}

fn f16_portable(w: &[u16], k: usize, p0: usize, p1: usize, x: &[f32], out: &mut [f32]) {
    for (p, o) in (p0..p1).zip(out.chunks_exact_mut(16)) {
        let mut acc = [0.0f32; 16];
        for (col, xj) in w[p * k * 16..(p + 1) * k * 16].chunks_exact(16).zip(x) {
            for l in 0..16 {
                acc[l] += half::f16::from_bits(col[l]).to_f32() * xj;
            }
        }
        o.copy_from_slice(&acc);
    }
}

fn bf16_portable(w: &[u16], k: usize, p0: usize, p1: usize, x: &[f32], out: &mut [f32]) {
    for (p, o) in (p0..p1).zip(out.chunks_exact_mut(16)) {
        let mut acc = [0.0f32; 16];
        for (pair, xs) in w[p * k * 16..(p + 1) * k * 16].chunks_exact(32).zip(x.chunks_exact(2)) {
            for l in 0..16 {
                acc[l] += from_bf16(pair[2 * l]) * xs[0] + from_bf16(pair[2 * l + 1]) * xs[1];
            }
        }
        o.copy_from_slice(&acc);
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;

    /// # Safety
    /// AVX-512F available; `w` holds panels `p0..p1` of `k` (even) columns, `x.len() >= k`,
    /// `out.len() >= (p1 - p0) * 16`.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn f32_avx512(w: &[f32], k: usize, p0: usize, p1: usize, x: &[f32], out: &mut [f32]) {
        let (wp, xp, op) = (w.as_ptr(), x.as_ptr(), out.as_mut_ptr());
        let stride = k * 16;
        let mut p = p0;
        // SAFETY (whole body): every offset stays inside the panels the caller vouched for.
        unsafe {
            while p + 4 <= p1 {
                let w0 = wp.add(p * stride);
                let (w1, w2, w3) = (w0.add(stride), w0.add(2 * stride), w0.add(3 * stride));
                let z = _mm512_setzero_ps();
                let (mut a0, mut a1, mut a2, mut a3, mut b0, mut b1, mut b2, mut b3) =
                    (z, z, z, z, z, z, z, z);
                let mut j = 0;
                while j < k {
                    let x0 = _mm512_set1_ps(*xp.add(j));
                    let x1 = _mm512_set1_ps(*xp.add(j + 1));
                    let o = j * 16;
                    a0 = _mm512_fmadd_ps(_mm512_loadu_ps(w0.add(o)), x0, a0);
                    a1 = _mm512_fmadd_ps(_mm512_loadu_ps(w1.add(o)), x0, a1);
                    a2 = _mm512_fmadd_ps(_mm512_loadu_ps(w2.add(o)), x0, a2);
                    a3 = _mm512_fmadd_ps(_mm512_loadu_ps(w3.add(o)), x0, a3);
                    b0 = _mm512_fmadd_ps(_mm512_loadu_ps(w0.add(o + 16)), x1, b0);
                    b1 = _mm512_fmadd_ps(_mm512_loadu_ps(w1.add(o + 16)), x1, b1);
                    b2 = _mm512_fmadd_ps(_mm512_loadu_ps(w2.add(o + 16)), x1, b2);
                    b3 = _mm512_fmadd_ps(_mm512_loadu_ps(w3.add(o + 16)), x1, b3);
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
                    let o = j * 16;
                    a0 = _mm512_fmadd_ps(_mm512_loadu_ps(w0.add(o)), _mm512_set1_ps(*xp.add(j)), a0);
                    b0 = _mm512_fmadd_ps(_mm512_loadu_ps(w0.add(o + 16)), _mm512_set1_ps(*xp.add(j + 1)), b0);
                    j += 2;
                }
                _mm512_storeu_ps(op.add((p - p0) * 16), _mm512_add_ps(a0, b0));
                p += 1;
            }
        }
    }

    /// # Safety
    /// As [`f32_avx512`], with `w` holding f16 bits in the f32 layout.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn f16_avx512(w: &[u16], k: usize, p0: usize, p1: usize, x: &[f32], out: &mut [f32]) {
        let (wp, xp, op) = (w.as_ptr(), x.as_ptr(), out.as_mut_ptr());
        let stride = k * 16;
        // SAFETY (whole body): every offset stays inside the panels the caller vouched for.
        unsafe {
            let ld = |p: *const u16| _mm512_cvtph_ps(_mm256_loadu_si256(p.cast()));
            let mut p = p0;
            while p + 4 <= p1 {
                let w0 = wp.add(p * stride);
                let (w1, w2, w3) = (w0.add(stride), w0.add(2 * stride), w0.add(3 * stride));
                let z = _mm512_setzero_ps();
                let (mut a0, mut a1, mut a2, mut a3, mut b0, mut b1, mut b2, mut b3) =
                    (z, z, z, z, z, z, z, z);
                let mut j = 0;
                while j < k {
                    let x0 = _mm512_set1_ps(*xp.add(j));
                    let x1 = _mm512_set1_ps(*xp.add(j + 1));
                    let o = j * 16;
                    a0 = _mm512_fmadd_ps(ld(w0.add(o)), x0, a0);
                    a1 = _mm512_fmadd_ps(ld(w1.add(o)), x0, a1);
                    a2 = _mm512_fmadd_ps(ld(w2.add(o)), x0, a2);
                    a3 = _mm512_fmadd_ps(ld(w3.add(o)), x0, a3);
                    b0 = _mm512_fmadd_ps(ld(w0.add(o + 16)), x1, b0);
                    b1 = _mm512_fmadd_ps(ld(w1.add(o + 16)), x1, b1);
                    b2 = _mm512_fmadd_ps(ld(w2.add(o + 16)), x1, b2);
                    b3 = _mm512_fmadd_ps(ld(w3.add(o + 16)), x1, b3);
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
                    let o = j * 16;
                    a0 = _mm512_fmadd_ps(ld(w0.add(o)), _mm512_set1_ps(*xp.add(j)), a0);
                    b0 = _mm512_fmadd_ps(ld(w0.add(o + 16)), _mm512_set1_ps(*xp.add(j + 1)), b0);
                    j += 2;
                }
                _mm512_storeu_ps(op.add((p - p0) * 16), _mm512_add_ps(a0, b0));
                p += 1;
            }
        }
    }

    /// # Safety
    /// AVX2, FMA and F16C available; otherwise as [`f16_avx512`].
    #[target_feature(enable = "avx2,fma,f16c")]
    pub(super) unsafe fn f16_avx2(w: &[u16], k: usize, p0: usize, p1: usize, x: &[f32], out: &mut [f32]) {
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
    /// As [`f32_avx512`], with `w` in the bf16 pair layout.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn bf16_avx512(w: &[u16], k: usize, p0: usize, p1: usize, x: &[f32], out: &mut [f32]) {
        let (wp, xp, op) = (w.as_ptr(), x.as_ptr(), out.as_mut_ptr());
        let stride = k * 16;
        let mask = _mm512_set1_epi32(0xFFFF_0000u32 as i32);
        // SAFETY (whole body): every offset stays inside the panels the caller vouched for.
        unsafe {
            let ld = |p: *const u16| -> (__m512, __m512) {
                let v = _mm512_loadu_si512(p.cast());
                (
                    _mm512_castsi512_ps(_mm512_slli_epi32::<16>(v)),
                    _mm512_castsi512_ps(_mm512_and_si512(v, mask)),
                )
            };
            let mut p = p0;
            while p + 4 <= p1 {
                let w0 = wp.add(p * stride);
                let (w1, w2, w3) = (w0.add(stride), w0.add(2 * stride), w0.add(3 * stride));
                let z = _mm512_setzero_ps();
                let (mut a0, mut a1, mut a2, mut a3, mut b0, mut b1, mut b2, mut b3) =
                    (z, z, z, z, z, z, z, z);
                let mut j = 0;
                while j < k {
                    let x0 = _mm512_set1_ps(*xp.add(j));
                    let x1 = _mm512_set1_ps(*xp.add(j + 1));
                    let o = j * 16;
                    let (l0, h0) = ld(w0.add(o));
                    let (l1, h1) = ld(w1.add(o));
                    let (l2, h2) = ld(w2.add(o));
                    let (l3, h3) = ld(w3.add(o));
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
                    let (l0, h0) = ld(w0.add(j * 16));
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
            let (h0, h1) = (super::to_bf16(xs[0]), super::to_bf16(xs[1]));
            let (l0, l1) =
                (super::to_bf16(xs[0] - super::from_bf16(h0)), super::to_bf16(xs[1] - super::from_bf16(h1)));
            *h = h0 as u32 | (h1 as u32) << 16;
            *l = l0 as u32 | (l1 as u32) << 16;
        }
    }

    /// # Safety
    /// AVX-512F and AVX512-BF16 available; `w` in the bf16 pair layout holds panels `p0..p1`
    /// of `k` columns, `hi.len() >= k / 2`, `lo.len() >= k / 2`, `out.len() >= (p1 - p0) * 16`.
    #[target_feature(enable = "avx512f,avx512bf16")]
    pub(super) unsafe fn bf16_dp_avx512(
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
                let (mut a0, mut a1, mut a2, mut a3, mut b0, mut b1, mut b2, mut b3) =
                    (z, z, z, z, z, z, z, z);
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

    /// As `quantise_body`, 16 columns at a time.
    ///
    /// # Safety
    /// AVX-512F available, `x.len()` a multiple of 16, `hi` and `lo` at least `x.len() / 4`.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn quantise_avx512(x: &[f32], hi: &mut [u32], lo: &mut [u32]) -> (f32, f32) {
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
            let (top, zero, byte) =
                (_mm512_set1_epi32(65535), _mm512_setzero_si512(), _mm512_set1_epi32(0xFF));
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
                let v =
                    _mm512_fmadd_ps(_mm512_cvtepi32_ps(ah), _mm512_set1_ps(256.0), _mm512_cvtepi32_ps(al));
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
                let (mut a0, mut a1, mut a2, mut a3, mut b0, mut b1, mut b2, mut b3) =
                    (z, z, z, z, z, z, z, z);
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

    /// # Safety
    /// AVX2 and FMA available; otherwise as [`f32_avx512`].
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn f32_avx2(w: &[f32], k: usize, p0: usize, p1: usize, x: &[f32], out: &mut [f32]) {
        let (wp, xp, op) = (w.as_ptr(), x.as_ptr(), out.as_mut_ptr());
        let stride = k * 16;
        // SAFETY (whole body): every offset stays inside the panels the caller vouched for.
        unsafe {
            let mut p = p0;
            while p + 2 <= p1 {
                let w0 = wp.add(p * stride);
                let w1 = w0.add(stride);
                let z = _mm256_setzero_ps();
                let (mut a0, mut a1, mut a2, mut a3, mut b0, mut b1, mut b2, mut b3) =
                    (z, z, z, z, z, z, z, z);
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
    /// As [`f32_avx2`], with `w` in the bf16 pair layout.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn bf16_avx2(w: &[u16], k: usize, p0: usize, p1: usize, x: &[f32], out: &mut [f32]) {
        let (wp, xp, op) = (w.as_ptr(), x.as_ptr(), out.as_mut_ptr());
        let stride = k * 16;
        let mask = _mm256_set1_epi32(0xFFFF_0000u32 as i32);
        // SAFETY (whole body): every offset stays inside the panels the caller vouched for.
        unsafe {
            let ld = |p: *const u16| -> (__m256, __m256) {
                let v = _mm256_loadu_si256(p.cast());
                (
                    _mm256_castsi256_ps(_mm256_slli_epi32::<16>(v)),
                    _mm256_castsi256_ps(_mm256_and_si256(v, mask)),
                )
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
}

// ---- elementwise parts -------------------------------------------------------------------

/// Coefficients of erf(x) ~ x P(x^2) / Q(x^2) on |x| <= 4 (fitted here by weighted least
/// squares against the double-precision erf; max error 1.5e-9 in f64, 4e-7 evaluated in f32;
/// GELU error at most 1.1e-6 (1 + |gelu|), worst for x near -5 where 1 + erf cancels).
#[allow(clippy::approx_constant)] // a fitted value near 2 / sqrt(pi), not the constant
const ERF_P: [f32; 7] = [
    1.128_379_2,
    0.184_710_15,
    0.054_332_374,
    0.003_839_495_9,
    0.000_382_683_5,
    4.780_308e-6,
    -1.366_555_2e-8,
];
const ERF_Q: [f32; 6] = [1.0, 0.497_028_66, 0.113_826_05, 0.015_453_418, 0.001_309_560_6, 6.400_709e-5];

/// Exact-GELU in f32 with a vectorisable erf.
#[inline(always)]
pub(crate) fn gelu(x: f32) -> f32 {
    let z = (x * std::f32::consts::FRAC_1_SQRT_2).clamp(-4.0, 4.0);
    let s = z * z;
    let mut p = ERF_P[6];
    for c in ERF_P[..6].iter().rev() {
        p = p * s + c;
    }
    let mut q = ERF_Q[5];
    for c in ERF_Q[..5].iter().rev() {
        q = q * s + c;
    }
    // erf(3.9) = 1 - 3.5e-8 rounds to 1 in f32; past it the fit's last bits would leak
    // a gelu(-x) ~ 1e-7 x tail.
    let erf = if z.abs() >= 3.9 { 1.0f32.copysign(z) } else { z * p / q };
    0.5 * x * (1.0 + erf)
}

macro_rules! dispatch {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident : $ty:ty),* $(,)?) => $body:ident) => {
        $(#[$m])*
        $vis fn $name(isa: Isa, $($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx512bw,avx2,fma")]
                unsafe fn avx512($($arg: $ty),*) { $body($($arg),*) }
                #[target_feature(enable = "avx2,fma")]
                unsafe fn avx2($($arg: $ty),*) { $body($($arg),*) }
                match isa {
                    // SAFETY: the ISA was detected at run time.
                    Isa::Avx512 | Isa::Avx512Bf16 => return unsafe { avx512($($arg),*) },
                    // SAFETY: as above.
                    Isa::Avx2 => return unsafe { avx2($($arg),*) },
                    Isa::Portable => {}
                }
            }
            let _ = isa;
            $body($($arg),*)
        }
    };
}

#[inline(always)]
fn fc1_body(acc: &[f32], c1: &[f32], tb: &[f32], h: &mut [f32]) {
    for (((h, a), c), t) in h.iter_mut().zip(acc).zip(c1).zip(tb) {
        *h = gelu(a + c + t);
    }
}

dispatch! {
    /// fc1 epilogue: `h = GELU(acc + c1 + tb)` (BatchNorm folded into all three).
    pub(crate) fn epi_fc1(acc: &[f32], c1: &[f32], tb: &[f32], h: &mut [f32]) => fc1_body
}

#[inline(always)]
fn skip_body(
    acc: &[f32],
    tb: &[f32],
    wy: &[f32],
    stride: usize,
    y: &[f32],
    prev: &[f32],
    inv_div: f32,
    h: &mut [f32],
) {
    let n = h.len();
    for ((h, a), t) in h.iter_mut().zip(acc).zip(tb) {
        *h = a + t;
    }
    for (j, yj) in y.iter().enumerate() {
        let col = &wy[j * stride..j * stride + n];
        for (h, w) in h.iter_mut().zip(col) {
            *h += w * yj;
        }
    }
    for (h, p) in h.iter_mut().zip(prev) {
        *h = gelu(*h) + p * inv_div;
    }
}

dispatch! {
    /// fc2/fc3 epilogue: `h = GELU(acc + tb + Wy y) + prev / 1.414`; `wy` holds the y columns
    /// transposed (`[A][stride]`, already offset to this row range).
    pub(crate) fn epi_skip(acc: &[f32], tb: &[f32], wy: &[f32], stride: usize, y: &[f32], prev: &[f32], inv_div: f32, h: &mut [f32]) => skip_body
}

#[inline(always)]
fn small_linear_t_body(wt: &[f32], b: &[f32], x: &[f32], slope: f32, out: &mut [f32]) {
    let n = out.len();
    out.copy_from_slice(&b[..n]);
    for (j, xj) in x.iter().enumerate() {
        for (o, w) in out.iter_mut().zip(&wt[j * n..(j + 1) * n]) {
            *o += w * xj;
        }
    }
    for o in out.iter_mut() {
        *o = if *o > 0.0 { *o } else { *o * slope };
    }
}

dispatch! {
    /// `out = LeakyReLU(W x + b)` with W stored transposed (`[x.len()][out.len()]`): the action
    /// embedding's first layer.
    pub(crate) fn small_linear_t(wt: &[f32], b: &[f32], x: &[f32], slope: f32, out: &mut [f32]) => small_linear_t_body
}

#[inline(always)]
fn dot_rows_body(w: &[f32], stride: usize, x: &[f32], pre: &[f32], out: &mut [f32]) {
    for (r, o) in out.iter_mut().enumerate() {
        let row = &w[r * stride..(r + 1) * stride];
        let mut acc = [0.0f32; 16];
        for (wc, xc) in row.chunks_exact(16).zip(x.chunks_exact(16)) {
            for l in 0..16 {
                acc[l] += wc[l] * xc[l];
            }
        }
        *o = pre[r] + acc.iter().sum::<f32>();
    }
}

dispatch! {
    /// `out[r] = pre[r] + W[r] . x` for a few row-major rows of length `stride` (a multiple
    /// of 16): fc4.
    pub(crate) fn dot_rows(w: &[f32], stride: usize, x: &[f32], pre: &[f32], out: &mut [f32]) => dot_rows_body
}

#[inline(always)]
fn leaky_body(v: &mut [f32], slope: f32) {
    for o in v.iter_mut() {
        *o = if *o > 0.0 { *o } else { *o * slope };
    }
}

dispatch! {
    /// In-place LeakyReLU.
    pub(crate) fn leaky(v: &mut [f32], slope: f32) => leaky_body
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_gelu_matches_libm() {
        let (mut worst, mut at) = (0.0f64, 0.0f32);
        for i in -200_000..=200_000 {
            let x = i as f32 * 1e-4;
            let exact = x as f64 * 0.5 * (1.0 + libm_erf(x as f64 / 2f64.sqrt()));
            let err = (gelu(x) as f64 - exact).abs() / (1.0 + exact.abs());
            if err > worst {
                (worst, at) = (err, x);
            }
        }
        // 4e-7 f32 evaluation error of erf near -1 (cancellation in 1 + erf), times |x|/2.
        assert!(worst < 1.5e-6, "worst {worst} at {at}");
        assert_eq!(gelu(100.0), 100.0);
        assert_eq!(gelu(-100.0), 0.0);
        assert!(gelu(f32::NAN).is_nan());
    }

    fn libm_erf(x: f64) -> f64 {
        // erf by its Taylor series (|x| < 3) or continued fraction of erfc, to 1e-12.
        if x.abs() < 3.0 {
            let (mut term, mut sum, mut n) = (x, x, 0.0f64);
            while term.abs() > 1e-17 {
                n += 1.0;
                term *= -x * x / n;
                sum += term / (2.0 * n + 1.0);
            }
            sum * 2.0 / std::f64::consts::PI.sqrt()
        } else {
            let a = x.abs();
            let mut f = 0.0;
            for k in (1..60).rev() {
                f = (k as f64 / 2.0) / (a + f);
            }
            let erfc = (-a * a).exp() / std::f64::consts::PI.sqrt() / (a + f);
            (1.0 - erfc).copysign(x)
        }
    }

    #[test]
    fn every_isa_computes_the_same_product() {
        for prec in [Precision::F32, Precision::F16, Precision::Bf16, Precision::Int8] {
            let (rows, cols) = (100, 72);
            let get = |r: usize, c: usize| ((r * 31 + c * 17) % 23) as f32 / 23.0 - 0.5;
            let m = Packed::new(rows, cols, cols, prec, get);
            let x: Vec<f32> =
                (0..m.cols).map(|j| if j < cols { (j as f32 * 0.3).sin() } else { 0.0 }).collect();
            for isa in [Isa::Portable, Isa::Avx2, Isa::Avx512, Isa::Avx512Bf16] {
                if !isa.available() {
                    eprintln!("skipping {isa:?}: not available on this CPU");
                    continue;
                }
                let mut out = vec![0.0; m.panels * 16];
                let mut scratch = vec![0u32; m.cols];
                gemv(isa, &m, 0, m.panels, &x, &mut out, &mut scratch);
                // And a partial range.
                let mut part = vec![0.0; 3 * 16];
                gemv(isa, &m, 2, 5, &x, &mut part, &mut scratch);
                for r in 0..rows {
                    let w = |c: usize| match prec {
                        Precision::Bf16 => from_bf16(to_bf16(get(r, c))),
                        Precision::F16 => half::f16::from_f32(get(r, c)).to_f32(),
                        _ => get(r, c),
                    };
                    let exact: f32 = (0..cols).map(|c| w(c) * x[c]).sum();
                    let tol = if prec == Precision::Int8 { 0.05 } else { 1e-4 };
                    assert!((out[r] - exact).abs() < tol, "{isa:?} {prec:?} row {r}: {} vs {exact}", out[r]);
                    if (32..80).contains(&r) {
                        assert_eq!(part[r - 32], out[r], "{isa:?} partial");
                    }
                }
                assert!(out[rows..].iter().all(|v| *v == 0.0));
            }
        }
    }

    #[test]
    fn quantisers_agree() {
        let x: Vec<f32> = (0..96).map(|i| ((i * 37 % 101) as f32 - 40.0) * 0.013).collect();
        let (mut h1, mut l1, mut h2, mut l2) =
            (vec![0u32; 24], vec![0u32; 24], vec![0u32; 24], vec![0u32; 24]);
        let a = quantise_body(&x, &mut h1, &mut l1);
        let b = quantise_u16(Isa::detect(), &x, &mut h2, &mut l2);
        assert_eq!(a, b);
        assert_eq!((h1, l1), (h2, l2));
    }

    #[test]
    fn bf16_rounds_to_nearest_even() {
        assert_eq!(to_bf16(1.0), 0x3F80);
        assert_eq!(from_bf16(to_bf16(1.0 + 1.0 / 256.0)), 1.0); // tie, to even
        assert_eq!(from_bf16(to_bf16(1.0 + 3.0 / 256.0)), 1.0 + 4.0 / 256.0); // tie, to even (up)
        assert!((from_bf16(to_bf16(3.3)) - 3.3).abs() < 3.3 / 256.0);
    }
}
