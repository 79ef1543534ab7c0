//! The elementwise epilogues of the products (bias, folded BatchNorm, exact GELU, residual) and
//! the small layers, each compiled for AVX-512, AVX2 and portable Rust from one body.

use super::Isa;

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
}
