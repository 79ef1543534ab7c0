//! Per-cell statistics: success rate, execution time of the successful trials, efficiency.

use crate::store::Row;

/// Linear-interpolation quantile `q` of sorted `v` (NaN when empty).
pub fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let x = q.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let (i, f) = (x.floor() as usize, x - x.floor());
    if i + 1 < v.len() { v[i] + f * (v[i + 1] - v[i]) } else { v[i] }
}

/// The statistics of a set of rows.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stats {
    /// Rows (trials).
    pub trials: usize,
    /// Successful rows.
    pub successes: usize,
    /// Times of the successful rows, sorted [s].
    pub times_s: Vec<f64>,
}

impl Stats {
    /// Of `rows`.
    pub fn of<'a>(rows: impl IntoIterator<Item = &'a Row<'a>>) -> Self {
        let mut s = Stats::default();
        for r in rows {
            s.trials += 1;
            if r.record.success {
                s.successes += 1;
                s.times_s.push(r.record.time_s);
            }
        }
        s.times_s.sort_by(f64::total_cmp);
        s
    }

    /// Success rate in [0, 1] (NaN without trials).
    pub fn rate(&self) -> f64 {
        if self.trials == 0 { f64::NAN } else { self.successes as f64 / self.trials as f64 }
    }

    /// Mean time of the successful trials [s].
    pub fn mean_time_s(&self) -> f64 {
        if self.times_s.is_empty() {
            f64::NAN
        } else {
            self.times_s.iter().sum::<f64>() / self.times_s.len() as f64
        }
    }

    /// The paper's efficiency: success rate over mean execution time [1/s].
    pub fn efficiency(&self) -> f64 {
        self.rate() / self.mean_time_s()
    }

    /// Quartile `q` of the successful trials' times [s].
    pub fn time_quantile(&self, q: f64) -> f64 {
        quantile(&self.times_s, q)
    }
}

#[cfg(test)]
mod tests {
    use super::quantile;

    #[test]
    fn quantiles_interpolate() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(quantile(&v, 1.0), 4.0);
        assert!((quantile(&v, 0.5) - 2.5).abs() < 1e-12);
        assert!((quantile(&v, 0.25) - 1.75).abs() < 1e-12);
        assert!(quantile(&[], 0.5).is_nan());
    }
}
