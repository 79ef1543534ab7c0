//! Per-feature statistics (min, max, mean, std, count), accumulated per episode and merged.

use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

/// Running statistics of a feature of width `n`, over its finite samples.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FeatureStats {
    /// Samples seen.
    pub count: u64,
    /// Per-value minimum.
    pub min: Vec<f64>,
    /// Per-value maximum.
    pub max: Vec<f64>,
    /// Per-value mean.
    pub mean: Vec<f64>,
    /// Per-value sum of squared deviations from the mean (Welford's M2).
    pub m2: Vec<f64>,
}

impl FeatureStats {
    /// Empty statistics of width `n` (min and max read 0 until a sample arrives, so that the
    /// JSON form never holds infinities).
    pub fn new(n: usize) -> Self {
        Self { count: 0, min: vec![0.0; n], max: vec![0.0; n], mean: vec![0.0; n], m2: vec![0.0; n] }
    }

    /// Adds one sample; skipped when any value is not finite.
    pub fn push(&mut self, x: &[f64]) {
        if x.len() != self.mean.len() || x.iter().any(|v| !v.is_finite()) {
            return;
        }
        let first = self.count == 0;
        self.count += 1;
        let n = self.count as f64;
        for (i, &v) in x.iter().enumerate() {
            self.min[i] = if first { v } else { self.min[i].min(v) };
            self.max[i] = if first { v } else { self.max[i].max(v) };
            let d = v - self.mean[i];
            self.mean[i] += d / n;
            self.m2[i] += d * (v - self.mean[i]);
        }
    }

    /// Merges another's samples into these (Chan et al.'s pairwise update).
    pub fn merge(&mut self, other: &Self) {
        if other.count == 0 || other.mean.len() != self.mean.len() {
            return;
        }
        if self.count == 0 {
            *self = other.clone();
            return;
        }
        let (na, nb) = (self.count as f64, other.count as f64);
        let n = na + nb;
        for i in 0..self.mean.len() {
            let d = other.mean[i] - self.mean[i];
            self.mean[i] += d * nb / n;
            self.m2[i] += other.m2[i] + d * d * na * nb / n;
            self.min[i] = self.min[i].min(other.min[i]);
            self.max[i] = self.max[i].max(other.max[i]);
        }
        self.count += other.count;
    }

    /// Population standard deviation per value.
    pub fn std(&self) -> Vec<f64> {
        let n = self.count.max(1) as f64;
        self.m2.iter().map(|m| (m / n).max(0.0).sqrt()).collect()
    }

    /// The `meta/stats.json` entry: lists of min, max, mean, std and count (`[N]`).
    pub fn to_json(&self) -> Value {
        let finite =
            |v: &[f64]| -> Vec<f64> { v.iter().map(|x| if x.is_finite() { *x } else { 0.0 }).collect() };
        json!({
            "min": finite(&self.min),
            "max": finite(&self.max),
            "mean": finite(&self.mean),
            "std": finite(&self.std()),
            "count": [self.count],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merge_equals_one_pass() {
        let xs: Vec<f64> = (0..100).map(|i| ((i * 37) % 11) as f64 * 0.5 - 2.0).collect();
        let mut all = FeatureStats::new(1);
        let mut a = FeatureStats::new(1);
        let mut b = FeatureStats::new(1);
        for (i, x) in xs.iter().enumerate() {
            all.push(&[*x]);
            if i < 37 { a.push(&[*x]) } else { b.push(&[*x]) }
        }
        a.merge(&b);
        assert_eq!(a.count, all.count);
        assert!((a.mean[0] - all.mean[0]).abs() < 1e-12);
        assert!((a.std()[0] - all.std()[0]).abs() < 1e-12);
        assert_eq!(a.min, all.min);
        assert_eq!(a.max, all.max);
    }
}
