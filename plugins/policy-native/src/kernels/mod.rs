//! The compute kernels: a panel-packed matrix-vector product in f32 or bf16 (f32 accumulation),
//! and the elementwise epilogues (bias, folded BatchNorm, exact GELU, residual).
//!
//! Matrices are packed in panels of 16 rows. f32: panel p, column j, row lane l at
//! `(p * K + j) * 16 + l`. bf16: columns in pairs, panel p, pair q, lane l, half h at
//! `((p * K/2 + q) * 16 + l) * 2 + h`, so that one 32-bit lane holds columns 2q (low half) and
//! 2q+1 (high half) of one row: a shift and a mask turn them into two f32 vectors.
//!
//! Each kernel exists for AVX-512F, AVX2+FMA (std::arch intrinsics, chosen at run time by
//! `is_x86_feature_detected!`) and portable Rust. This module packs ([`packed`]) and dispatches;
//! the AVX-512 f32, f16 and bf16 products are one kernel (`avx512::panels`) over the step that
//! loads two columns of a panel as f32 (`load`).

#![allow(clippy::too_many_arguments)]

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;
mod epilogue;
mod isa;
#[cfg(target_arch = "x86_64")]
mod load;
mod packed;
mod portable;
mod precision;

pub(crate) use epilogue::{dot_rows, epi_fc1, epi_skip, leaky, small_linear_t};
pub use isa::Isa;
use packed::Data;
pub(crate) use packed::Packed;
pub use precision::Precision;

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
            unsafe { avx512::i8_vnni(w.as_slice(), k, p0, p1, hi, lo, scale, rsum, min, delta, out) };
            return;
        }
        portable::product_i8(w.as_slice(), k, p0, p1, hi, lo, scale, rsum, min, delta, out);
        return;
    }
    match (&m.data, isa) {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the ISA was detected at run time; sizes were checked above.
        (Data::F32(w), Isa::Avx512 | Isa::Avx512Bf16) => unsafe {
            avx512::panels::<load::F32>(w.as_slice(), k, p0, p1, x, out)
        },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        (Data::Bf16(w), Isa::Avx512Bf16) => unsafe {
            let (hi, lo) = scratch[..k].split_at_mut(k / 2);
            avx512::split_bf16(&x[..k], hi, lo);
            avx512::bf16_dp(w.as_slice(), k, p0, p1, hi, lo, out)
        },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        (Data::Bf16(w), Isa::Avx512) => unsafe {
            avx512::panels::<load::Bf16Pair>(w.as_slice(), k, p0, p1, x, out)
        },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        (Data::F32(w), Isa::Avx2) => unsafe { avx2::product_f32(w.as_slice(), k, p0, p1, x, out) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        (Data::Bf16(w), Isa::Avx2) => unsafe { avx2::product_bf16(w.as_slice(), k, p0, p1, x, out) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        (Data::F16(w), Isa::Avx512 | Isa::Avx512Bf16) => unsafe {
            avx512::panels::<load::F16>(w.as_slice(), k, p0, p1, x, out)
        },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above (F16C comes with every AVX2 CPU this selects; checked anyway).
        (Data::F16(w), Isa::Avx2) if std::arch::is_x86_feature_detected!("f16c") => unsafe {
            avx2::product_f16(w.as_slice(), k, p0, p1, x, out)
        },
        (Data::F16(w), _) => portable::product_f16(w.as_slice(), k, p0, p1, x, out),
        (Data::F32(w), _) => portable::product_f32(w.as_slice(), k, p0, p1, x, out),
        (Data::Bf16(w), _) => portable::product_bf16(w.as_slice(), k, p0, p1, x, out),
        (Data::I8(..), _) => {}
    }
}

fn quantise_u16(isa: Isa, x: &[f32], hi: &mut [u32], lo: &mut [u32]) -> (f32, f32) {
    #[cfg(target_arch = "x86_64")]
    if matches!(isa, Isa::Avx512 | Isa::Avx512Bf16)
        && x.len().is_multiple_of(16)
        && hi.len() >= x.len() / 4
        && lo.len() >= x.len() / 4
    {
        // SAFETY: the ISA was detected at run time; sizes checked just above.
        return unsafe { avx512::quantise(x, hi, lo) };
    }
    let _ = isa;
    portable::quantise(x, hi, lo)
}

#[cfg(test)]
mod tests {
    use super::packed::{from_bf16, to_bf16};
    use super::*;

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
        let a = portable::quantise(&x, &mut h1, &mut l1);
        let b = quantise_u16(Isa::detect(), &x, &mut h2, &mut l2);
        assert_eq!(a, b);
        assert_eq!((h1, l1), (h2, l2));
    }
}
