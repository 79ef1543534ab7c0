//! The weight precision of the large matrices.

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
