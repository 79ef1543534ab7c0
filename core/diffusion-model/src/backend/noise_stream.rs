//! The seeded noise of one backend instance: one action's buffer, refilled per action.

use crate::noise::{fill_standard_normal, noise_rng};
use rand_chacha::ChaCha8Rng;

/// The generator of a seed and the buffer one action consumes (layout of [`crate::noise`]).
#[derive(Clone, Debug)]
pub struct NoiseStream {
    rng: ChaCha8Rng,
    buf: Vec<f32>,
}

impl NoiseStream {
    /// The stream of `seed`, `len` values per action (0: the engine draws its own noise).
    pub fn new(seed: u64, len: usize) -> Self {
        Self { rng: noise_rng(seed), buf: vec![0.0; len] }
    }

    /// Restarts the stream.
    pub fn reseed(&mut self, seed: u64) {
        self.rng = noise_rng(seed);
    }

    /// Values per action.
    pub fn len(&self) -> usize {
        self.buf.len()
    }

    /// Whether actions consume no noise from this stream.
    pub fn is_empty(&self) -> bool {
        self.buf.is_empty()
    }

    /// Draws the next action's noise (no allocation).
    pub fn draw(&mut self) -> &[f32] {
        self.draw_scaled(1.0)
    }

    /// Draws the next action's noise scaled by `scale` (the sampler's temperature: 1 the
    /// trained distribution, 0 no noise at all, the mean path from y_T = 0). No allocation.
    pub fn draw_scaled(&mut self, scale: f32) -> &[f32] {
        fill_standard_normal(&mut self.rng, &mut self.buf);
        if scale != 1.0 {
            self.buf.iter_mut().for_each(|v| *v *= scale);
        }
        &self.buf
    }

    /// The last noise drawn.
    pub fn current(&self) -> &[f32] {
        &self.buf
    }
}

impl Default for NoiseStream {
    /// The stream of seed 0 with an empty buffer (a placeholder while the buffer is lent out).
    fn default() -> Self {
        Self::new(0, 0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_what_the_shared_generator_draws() {
        let mut s = NoiseStream::new(7, 13);
        let mut rng = noise_rng(7);
        let mut want = vec![0.0f32; 13];
        for _ in 0..3 {
            fill_standard_normal(&mut rng, &mut want);
            assert_eq!(s.draw(), &want[..]);
        }
        s.reseed(7);
        let mut rng = noise_rng(7);
        fill_standard_normal(&mut rng, &mut want);
        let half: Vec<f32> = want.iter().map(|v| v * 0.5).collect();
        assert_eq!(s.draw_scaled(0.5), &half[..]);
        assert!(s.draw_scaled(0.0).iter().all(|v| *v == 0.0));
        s.reseed(7);
        let mut rng = noise_rng(7);
        fill_standard_normal(&mut rng, &mut want);
        assert_eq!(s.draw(), &want[..]);
        assert_eq!(s.current(), &want[..]);
    }
}
