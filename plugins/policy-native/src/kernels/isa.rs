//! Which instruction set the kernels run on, detected at run time.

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
