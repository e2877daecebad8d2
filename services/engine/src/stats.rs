//! Error statistics of a run: RMS, 95th percentile and maximum of a scalar error series, and
//! running means of consistency statistics (NEES, NIS).

use serde::Serialize;

/// Summary of one error series (same unit as the samples). Empty series give `None` fields,
/// written as JSON `null`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ErrorStats {
    /// Number of samples.
    pub count: usize,
    /// Root mean square.
    pub rms: Option<f64>,
    /// 95th percentile, nearest-rank definition (the smallest sample with at least 95 % of the
    /// samples at or below it; Hyndman and Fan 1996, definition 1).
    pub p95: Option<f64>,
    /// Largest sample.
    pub max: Option<f64>,
}

/// A series of non-negative magnitudes (errors after the convergence time; latencies).
#[derive(Clone, Debug, Default)]
pub struct ErrorSeries {
    samples: Vec<f64>,
}

impl ErrorSeries {
    /// An empty series with room for `capacity` samples (allocated once, before the run).
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            samples: Vec::with_capacity(capacity),
        }
    }

    /// Adds one sample; a non-finite one (NaN: no estimate yet, no sun vector) is skipped, since
    /// a missing estimate is not an error of zero.
    pub fn push(&mut self, value: f64) {
        if value.is_finite() {
            self.samples.push(value);
        }
    }

    /// RMS, p95 and max of the samples so far.
    pub fn stats(&self) -> ErrorStats {
        let count = self.samples.len();
        if count == 0 {
            return ErrorStats::default();
        }
        let sorted = self.sorted();
        let mean_square = self.samples.iter().map(|e| e * e).sum::<f64>() / count as f64;
        ErrorStats {
            count,
            rms: Some(mean_square.sqrt()),
            p95: nearest_rank(&sorted, 0.95),
            max: sorted.last().copied(),
        }
    }

    /// The quantiles `ps` (each in (0, 1]) of the samples so far, nearest-rank definition;
    /// `None` without samples.
    pub fn quantiles<const N: usize>(&self, ps: [f64; N]) -> [Option<f64>; N] {
        let sorted = self.sorted();
        ps.map(|p| nearest_rank(&sorted, p))
    }

    /// Number of samples so far.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// No samples yet.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    fn sorted(&self) -> Vec<f64> {
        let mut sorted = self.samples.clone();
        sorted.sort_by(f64::total_cmp);
        sorted
    }
}

/// The nearest-rank `p` quantile of ascending samples: the smallest sample with at least a
/// fraction `p` of the samples at or below it (Hyndman and Fan 1996, definition 1).
fn nearest_rank(sorted: &[f64], p: f64) -> Option<f64> {
    let count = sorted.len();
    let rank = (p * count as f64).ceil() as usize;
    (count > 0).then(|| sorted[rank.clamp(1, count) - 1])
}

/// Running mean of a consistency statistic (NEES or NIS) and its degrees of freedom.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct MeanStat {
    /// Degrees of freedom of each sample (its expectation for a consistent filter).
    pub dof: usize,
    /// Number of samples.
    pub count: u64,
    /// Mean, `None` without samples.
    pub mean: Option<f64>,
    #[serde(skip)]
    sum: f64,
}

impl MeanStat {
    /// An empty mean of a statistic with `dof` degrees of freedom.
    pub fn new(dof: usize) -> Self {
        Self {
            dof,
            ..Self::default()
        }
    }

    /// Adds one sample (non-finite samples are skipped).
    pub fn push(&mut self, value: f64) {
        if value.is_finite() {
            self.sum += value;
            self.count += 1;
            self.mean = Some(self.sum / self.count as f64);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rms_percentile_and_max_of_a_known_series() {
        let mut series = ErrorSeries::with_capacity(100);
        // 1, 2, ..., 100 in scrambled order: RMS = sqrt(sum k^2 / 100) = sqrt(3383.5).
        for k in 0..100u32 {
            series.push(f64::from((k * 37) % 100 + 1));
        }
        series.push(f64::NAN);
        let stats = series.stats();
        assert_eq!(stats.count, 100);
        assert_eq!(stats.rms, Some(3383.5f64.sqrt()));
        // Nearest rank: ceil(0.95 * 100) = 95th smallest = 95.
        assert_eq!(stats.p95, Some(95.0));
        assert_eq!(stats.max, Some(100.0));
        assert_eq!(ErrorSeries::default().stats(), ErrorStats::default());
        // ceil(0.5 * 100) = 50th, ceil(0.99 * 100) = 99th, ceil(0.001 * 100) = 1st.
        assert_eq!(
            series.quantiles([0.5, 0.99, 0.001, 1.0]),
            [Some(50.0), Some(99.0), Some(1.0), Some(100.0)]
        );
        assert_eq!(series.len(), 100);
        assert_eq!(ErrorSeries::default().quantiles([0.5]), [None]);
    }

    #[test]
    fn mean_of_consistency_samples() {
        let mut mean = MeanStat::new(3);
        [2.0, 4.0, f64::INFINITY, 3.0]
            .into_iter()
            .for_each(|v| mean.push(v));
        assert_eq!((mean.count, mean.mean), (3, Some(3.0)));
    }
}
