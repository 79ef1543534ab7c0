//! The products in plain Rust: what a CPU without AVX2 runs, and the reference of the others.

use super::packed::from_bf16;

/// Quantises x to 16 bits, `x ~ min + delta q`, and stores the high and low bytes of q, four
/// columns per u32. Returns (min, delta).
#[inline(always)]
pub(super) fn quantise(x: &[f32], hi: &mut [u32], lo: &mut [u32]) -> (f32, f32) {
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

pub(super) fn product_i8(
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

pub(super) fn product_f32(w: &[f32], k: usize, p0: usize, p1: usize, x: &[f32], out: &mut [f32]) {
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

pub(super) fn product_f16(w: &[u16], k: usize, p0: usize, p1: usize, x: &[f32], out: &mut [f32]) {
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

pub(super) fn product_bf16(w: &[u16], k: usize, p0: usize, p1: usize, x: &[f32], out: &mut [f32]) {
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
