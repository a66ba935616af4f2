//! A fixed-size latency histogram for the companion's hot path (no allocation after
//! construction).
//!
//! Input: durations in seconds (wall clock, measured by the async edge); output: count,
//! percentiles and maximum in microseconds. Bins are 1 µs wide up to [`LatencyHistogram::SPAN_US`];
//! longer samples land in one overflow bin (their exact maximum is still kept), so a percentile
//! that falls in the overflow bin is reported as `f64::INFINITY` rather than guessed.

/// Histogram of latencies with 1 µs bins.
#[derive(Debug, Clone)]
pub struct LatencyHistogram {
    bins: Vec<u32>,
    overflow: u64,
    count: u64,
    max_us: f64,
}

/// What a [`LatencyHistogram`] summarises to (all µs).
#[derive(Debug, Clone, Copy, Default, serde::Serialize, PartialEq)]
pub struct LatencySummary {
    pub count: u64,
    pub p50_us: f64,
    pub p99_us: f64,
    pub p999_us: f64,
    pub max_us: f64,
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        Self::new()
    }
}

impl LatencyHistogram {
    /// Range covered by 1 µs bins (µs); 20 ms.
    pub const SPAN_US: usize = 20_000;

    pub fn new() -> Self {
        Self {
            bins: vec![0; Self::SPAN_US],
            overflow: 0,
            count: 0,
            max_us: 0.0,
        }
    }

    /// Record one latency (s). Negative or non-finite values are ignored.
    pub fn record_s(&mut self, s: f64) {
        if !(s.is_finite() && s >= 0.0) {
            return;
        }
        let us = s * 1e6;
        self.count += 1;
        self.max_us = self.max_us.max(us);
        let i = us as usize;
        if i < Self::SPAN_US {
            self.bins[i] = self.bins[i].saturating_add(1);
        } else {
            self.overflow += 1;
        }
    }

    /// Upper edge (µs) of the bin holding the p-quantile (p in [0, 1]); NaN when empty.
    pub fn percentile_us(&self, p: f64) -> f64 {
        if self.count == 0 {
            return f64::NAN;
        }
        let rank = ((self.count as f64 * p.clamp(0.0, 1.0)).ceil() as u64).max(1);
        let mut seen = 0u64;
        for (i, &n) in self.bins.iter().enumerate() {
            seen += n as u64;
            if seen >= rank {
                return ((i + 1) as f64).min(self.max_us.max(i as f64));
            }
        }
        f64::INFINITY
    }

    pub fn summary(&self) -> LatencySummary {
        LatencySummary {
            count: self.count,
            p50_us: self.percentile_us(0.5),
            p99_us: self.percentile_us(0.99),
            p999_us: self.percentile_us(0.999),
            max_us: if self.count == 0 {
                f64::NAN
            } else {
                self.max_us
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_known_samples() {
        let mut h = LatencyHistogram::new();
        for us in 1..=100 {
            h.record_s(us as f64 * 1e-6 - 0.5e-6);
        }
        let s = h.summary();
        assert_eq!(s.count, 100);
        assert_eq!(s.p50_us, 50.0);
        assert_eq!(s.p99_us, 99.0);
        assert!((s.max_us - 99.5).abs() < 1e-9);
    }

    #[test]
    fn overflow_is_reported_not_guessed() {
        let mut h = LatencyHistogram::new();
        h.record_s(1e-6);
        h.record_s(0.5);
        assert_eq!(h.percentile_us(1.0), f64::INFINITY);
        assert!((h.summary().max_us - 5e5).abs() < 1e-6);
        h.record_s(f64::NAN);
        h.record_s(-1.0);
        assert_eq!(h.summary().count, 2);
    }

    #[test]
    fn empty_is_nan() {
        assert!(LatencyHistogram::new().summary().p50_us.is_nan());
    }
}
