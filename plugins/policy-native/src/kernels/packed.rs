//! Matrices packed in 16-row panels, in each weight precision (layouts in [`super`]).

use super::Precision;
use crate::buf::Aligned;

/// f32 to bf16 bits, round to nearest even: `half`'s conversion, which gives the same bits as
/// adding `0x7FFF + lsb` and truncating for every f32 that is not NaN (checked over all 2^32
/// patterns when this replaced that formula; NaN never reaches it: weights are checked finite
/// at load).
pub(crate) fn to_bf16(v: f32) -> u16 {
    half::bf16::from_f32(v).to_bits()
}

/// bf16 bits to f32 (exact).
pub(crate) fn from_bf16(h: u16) -> f32 {
    half::bf16::from_bits(h).to_f32()
}

pub(super) enum Data {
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
    pub(super) data: Data,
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The conversion `half` replaced: add 0x7FFF plus the kept lowest bit, truncate.
    fn to_bf16_by_carry(v: f32) -> u16 {
        let b = v.to_bits();
        (b.wrapping_add(0x7FFF + ((b >> 16) & 1)) >> 16) as u16
    }

    #[test]
    fn bf16_rounds_to_nearest_even() {
        assert_eq!(to_bf16(1.0), 0x3F80);
        assert_eq!(from_bf16(to_bf16(1.0 + 1.0 / 256.0)), 1.0); // tie, to even
        assert_eq!(from_bf16(to_bf16(1.0 + 3.0 / 256.0)), 1.0 + 4.0 / 256.0); // tie, to even (up)
        assert!((from_bf16(to_bf16(3.3)) - 3.3).abs() < 3.3 / 256.0);
    }

    #[test]
    fn half_gives_the_bits_of_the_carry_formula() {
        // Every pattern whose low 16 bits are a tie, just below or just above one (where the
        // two could differ), and a stride through the rest; NaNs excluded (never converted).
        let mut checked = 0u64;
        for hi in 0..=0xFFFFu32 {
            for lo in [0u32, 1, 0x7FFF, 0x8000, 0x8001, 0xFFFF, hi.wrapping_mul(40_503) & 0xFFFF] {
                let v = f32::from_bits(hi << 16 | lo);
                if v.is_nan() {
                    continue;
                }
                assert_eq!(to_bf16(v), to_bf16_by_carry(v), "{:#010x}", v.to_bits());
                assert_eq!(from_bf16(to_bf16(v)).to_bits(), (to_bf16_by_carry(v) as u32) << 16);
                checked += 1;
            }
        }
        assert!(checked > 400_000);
    }
}
