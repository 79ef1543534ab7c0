//! The sampler's Gaussian noise, drawn the same way by every backend so that the same seed
//! gives the same action everywhere.
//!
//! Layout of one action's noise buffer (`ModelConfig::noise_len` values): the initial y
//! (`action_dim`), then z of calls 0..T-1 (`action_dim` each; calls with i = 1 use z = 0).
//! Values are drawn from ChaCha8 by the Box-Muller transform in f64, in buffer order.

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};

/// The noise generator of a seed.
pub fn noise_rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// Fills `out` with standard normal values.
pub fn fill_standard_normal(rng: &mut ChaCha8Rng, out: &mut [f32]) {
    let mut pairs = out.chunks_exact_mut(2);
    for p in &mut pairs {
        let (a, b) = box_muller(rng);
        p[0] = a;
        p[1] = b;
    }
    for v in pairs.into_remainder() {
        *v = box_muller(rng).0;
    }
}

// Hand-written rather than a distribution crate's sampler on purpose: this exact stream is the
// backends' agreement contract (native, ONNX and Torch give the same action for a seed) and the
// measured success counts were sampled from it; another sampler would change both.
fn box_muller(rng: &mut ChaCha8Rng) -> (f32, f32) {
    // u1 in (0, 1], u2 in [0, 1).
    let u1 = ((rng.next_u64() >> 11) as f64 + 1.0) * (1.0 / (1u64 << 53) as f64);
    let u2 = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    let r = (-2.0 * u1.ln()).sqrt();
    let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
    ((r * c) as f32, (r * s) as f32)
}
