//! Per-tick compute time, recorded without allocating: a fixed log-linear histogram (8 sub-buckets
//! per power of two, so any percentile is within 12.5 % of the true value) and an overrun count.

/// Sub-buckets per power of two.
const SUB: usize = 8;
/// Powers of two covered (1 ns .. about 18 s).
const OCTAVES: usize = 35;

/// Histogram of tick compute times in nanoseconds.
#[derive(Clone, Debug)]
pub struct TickTimer {
    counts: [u64; OCTAVES * SUB],
    total: u64,
    max_ns: u64,
    sum_ns: u128,
    budget_ns: u64,
    overruns: u64,
}

impl TickTimer {
    /// A timer counting ticks longer than `budget_ns` as overruns.
    pub fn new(budget_ns: u64) -> Self {
        Self { counts: [0; OCTAVES * SUB], total: 0, max_ns: 0, sum_ns: 0, budget_ns, overruns: 0 }
    }

    fn bucket(ns: u64) -> usize {
        if ns < SUB as u64 {
            return ns as usize;
        }
        let octave = 63 - ns.leading_zeros() as usize; // >= 3
        let shift = octave - 3;
        let sub = ((ns >> shift) as usize) & (SUB - 1);
        ((octave - 2) * SUB + sub).min(OCTAVES * SUB - 1)
    }

    /// Lower edge of a bucket [ns].
    fn bucket_floor(b: usize) -> u64 {
        if b < SUB {
            return b as u64;
        }
        let octave = b / SUB + 2;
        let sub = (b % SUB) as u64;
        (SUB as u64 + sub) << (octave - 3)
    }

    /// Records one tick.
    pub fn record(&mut self, ns: u64) {
        self.counts[Self::bucket(ns)] += 1;
        self.total += 1;
        self.sum_ns += ns as u128;
        self.max_ns = self.max_ns.max(ns);
        if ns > self.budget_ns {
            self.overruns += 1;
        }
    }

    /// Adds another timer's counts (for summaries over trials).
    pub fn merge(&mut self, other: &TickTimer) {
        for (a, b) in self.counts.iter_mut().zip(other.counts.iter()) {
            *a += b;
        }
        self.total += other.total;
        self.sum_ns += other.sum_ns;
        self.max_ns = self.max_ns.max(other.max_ns);
        self.overruns += other.overruns;
    }

    /// Ticks recorded.
    pub fn count(&self) -> u64 {
        self.total
    }

    /// Ticks over budget.
    pub fn overruns(&self) -> u64 {
        self.overruns
    }

    /// Longest tick [ns].
    pub fn max_ns(&self) -> u64 {
        self.max_ns
    }

    /// Mean tick [ns].
    pub fn mean_ns(&self) -> f64 {
        if self.total == 0 { 0.0 } else { self.sum_ns as f64 / self.total as f64 }
    }

    /// The `q` quantile (0..1) [ns], as the lower edge of its bucket.
    pub fn quantile_ns(&self, q: f64) -> u64 {
        if self.total == 0 {
            return 0;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.total as f64).ceil() as u64).max(1);
        let mut seen = 0;
        for (b, c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return Self::bucket_floor(b).min(self.max_ns);
            }
        }
        self.max_ns
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_are_within_a_bucket() {
        let mut t = TickTimer::new(1_000_000);
        for ns in 1..=10_000u64 {
            t.record(ns * 100);
        }
        let p50 = t.quantile_ns(0.5) as f64;
        let p99 = t.quantile_ns(0.99) as f64;
        assert!((p50 / 500_000.0 - 1.0).abs() < 0.125, "{p50}");
        assert!((p99 / 990_000.0 - 1.0).abs() < 0.125, "{p99}");
        assert_eq!(t.overruns(), 0);
        t.record(2_000_000);
        assert_eq!(t.overruns(), 1);
    }

    #[test]
    fn buckets_are_monotonic() {
        let mut last = 0;
        for ns in 0..100_000u64 {
            let b = TickTimer::bucket(ns);
            assert!(b >= last);
            assert!(TickTimer::bucket_floor(b) <= ns);
            last = b;
        }
    }
}
