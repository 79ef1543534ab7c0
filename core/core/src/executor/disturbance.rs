//! A random wrench added to the executed command while demonstrations are recorded, so the
//! data shows the expert correcting states it would not reach on its own (DART, Laskey et al.
//! 2017). A policy trained on unperturbed demonstrations only ever saw the expert's own narrow
//! path; in closed loop its small errors take it off that path, where it has no data. The
//! label stays the expert's intended command: the equivalent action (a_eq) is computed from
//! the wrench before the disturbance is added, so the policy learns the correction, not the
//! push.
//!
//! The disturbance is a piecewise-linear wrench in the TCP frame: every `period_s` a new
//! target is drawn uniformly in [-a, a] per axis (a = the amplitude times an episode scale
//! drawn in [0, 1], so a dataset holds clean and strongly perturbed episodes alike), and the
//! applied wrench ramps from the previous target to it over the period, so it has no steps
//! that would excite the contact. It runs only while a primitive the policy replaces is
//! active (not in the `skip` primitives, which are approach and contact for the paper's
//! tree). Allocation-free per tick.

use crate::spatial::Wrench;
use crate::tree::TreeRuntime;
use crate::tree::load::NodeKind;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// What to add, and where.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DisturbanceSpec {
    /// Largest disturbance per axis in the TCP frame: fx, fy, fz [N], tx, ty, tz [Nm].
    pub amplitude: [f64; 6],
    /// Time between two drawn targets [s] (> 0).
    pub period_s: f64,
    /// Primitives during which nothing is added (by registry name).
    pub skip: Vec<String>,
}

/// The running disturbance of one executor.
pub(crate) struct Disturbance {
    spec: DisturbanceSpec,
    /// Per leaf id: whether the disturbance runs while that leaf writes the command.
    leaf_active: Vec<bool>,
    rng: ChaCha8Rng,
    scale: f64,
    from: [f64; 6],
    to: [f64; 6],
    segment_start_s: f64,
}

impl Disturbance {
    pub(crate) fn new(spec: DisturbanceSpec, tree: &TreeRuntime) -> Self {
        let mut leaf_active = Vec::new();
        let mut id = 0u32;
        while let Some(node) = tree.leaf_node(id) {
            let skipped = match &node.kind {
                NodeKind::Action { primitive, .. } => spec.skip.iter().any(|s| s == primitive),
                _ => true,
            };
            leaf_active.push(!skipped);
            id += 1;
        }
        let mut d = Self {
            spec,
            leaf_active,
            rng: ChaCha8Rng::seed_from_u64(0),
            scale: 0.0,
            from: [0.0; 6],
            to: [0.0; 6],
            segment_start_s: f64::NAN,
        };
        // Ticks computed outside a trial (benchmarks, tests) run as trial seed 0.
        d.reset(0);
        d
    }

    /// Starts a trial: its own stream from the world seed, a new episode scale, zero wrench.
    pub(crate) fn reset(&mut self, seed: u64) {
        // Apart from every other stream seeded by the same trial seed.
        self.rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6a09_e667_f3bc_c908);
        self.scale = self.rng.random::<f64>();
        self.from = [0.0; 6];
        self.to = [0.0; 6];
        self.segment_start_s = f64::NAN;
    }

    /// The wrench to add at `time_s` (TCP frame) while leaf `leaf` writes the command; zero
    /// outside the disturbed primitives. The first disturbed tick starts a ramp from zero.
    pub(crate) fn sample(&mut self, time_s: f64, leaf: Option<u32>) -> Wrench {
        let active = leaf.and_then(|l| self.leaf_active.get(l as usize).copied()).unwrap_or(false);
        if !active {
            return Wrench::zeros();
        }
        if self.segment_start_s.is_nan() {
            self.segment_start_s = time_s;
            self.draw();
        }
        while time_s - self.segment_start_s >= self.spec.period_s {
            self.segment_start_s += self.spec.period_s;
            self.from = self.to;
            self.draw();
        }
        let s = ((time_s - self.segment_start_s) / self.spec.period_s).clamp(0.0, 1.0);
        Wrench::from_fn(|i, _| self.from[i] + s * (self.to[i] - self.from[i]))
    }

    fn draw(&mut self) {
        for i in 0..6 {
            let u = self.rng.random::<f64>() * 2.0 - 1.0;
            self.to[i] = u * self.scale * self.spec.amplitude[i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disturbance(amplitude: [f64; 6]) -> Disturbance {
        Disturbance {
            spec: DisturbanceSpec { amplitude, period_s: 0.1, skip: vec![] },
            leaf_active: vec![false, true],
            rng: ChaCha8Rng::seed_from_u64(0),
            scale: 0.0,
            from: [0.0; 6],
            to: [0.0; 6],
            segment_start_s: f64::NAN,
        }
    }

    #[test]
    fn bounded_continuous_and_off_in_skipped_leaves() {
        let amp = [3.0, 3.0, 2.0, 0.3, 0.3, 0.1];
        let mut d = disturbance(amp);
        d.reset(7);
        assert_eq!(d.sample(0.0, Some(0)), Wrench::zeros(), "skipped leaf");
        assert_eq!(d.sample(0.0, None), Wrench::zeros(), "no leaf");
        let mut prev = d.sample(0.001, Some(1));
        assert_eq!(prev, Wrench::zeros(), "the ramp starts at zero");
        let mut peak = Wrench::zeros();
        for k in 2..5000 {
            let w = d.sample(k as f64 * 0.001, Some(1));
            for i in 0..6 {
                assert!(w[i].abs() <= amp[i] + 1e-12, "axis {i}: {} beyond {}", w[i], amp[i]);
                // One tick of a 0.1 s ramp moves at most 2a/100.
                assert!((w[i] - prev[i]).abs() <= 2.0 * amp[i] / 100.0 + 1e-9, "step on axis {i}");
                peak[i] = peak[i].max(w[i].abs());
            }
            prev = w;
        }
        assert!(peak.iter().zip(amp).all(|(p, a)| *p > 0.0 || a == 0.0), "it moves: {peak:?}");
    }

    #[test]
    fn same_seed_same_stream() {
        let mut a = disturbance([1.0; 6]);
        let mut b = disturbance([1.0; 6]);
        a.reset(3);
        b.reset(3);
        for k in 0..500 {
            assert_eq!(a.sample(k as f64 * 0.001, Some(1)), b.sample(k as f64 * 0.001, Some(1)));
        }
        b.reset(4);
        a.reset(3);
        let differs =
            (1..500).any(|k| a.sample(k as f64 * 0.001, Some(1)) != b.sample(k as f64 * 0.001, Some(1)));
        assert!(differs);
    }
}
