//! Sample-rate-aware link timing: the gap reset, staleness and sample-age limits in force,
//! each the larger of its configured value and a multiple of the measured gyro sample
//! interval, so that a 25-50 Hz autopilot stream (ArduPlane: 40 Hz with up to 41 ms between
//! samples) is not judged by limits of 1-4 sample periods.
//!
//! Input: the interval (s, autopilot clock: µs timestamps) between consecutive admitted gyro
//! samples ([`Timing::on_interval`]). Output: the effective [`LinkTiming`] (s), the one set
//! of limits that ingest (`align`, `aligned`, `check_stale`), the estimator and the
//! diagnoser all use, so they never disagree.
//!
//! The measured interval is the median of the last [`INTERVAL_WINDOW`] intervals (robust to
//! a single gap or a burst; a fixed ring, no allocation), once [`MIN_INTERVALS`] were seen.
//! Effective values:
//! - `gap_reset_s` = max(configured, [`GAP_RESET_SAMPLES`] × interval);
//! - `max_sample_age_s` = max(configured, [`SAMPLE_AGE_SAMPLES`] × interval);
//! - `stale_timeout_s` = max(configured, [`STALE_SAMPLES`] × interval).
//!
//! A measured interval above [`MAX_SCALED_INTERVAL_S`] (a stream slower than 20 Hz, e.g. an
//! autopilot's 1 Hz default before the stream requests are granted) scales nothing: the
//! estimators are not meant to integrate over such steps, and the configured limits hold.
//! At the built-in SITL's 250 Hz and faster every multiple is below its default: nothing
//! changes there.

use crate::config::CompanionParams;

/// Gap reset after this many measured sample intervals (a 41 ms jitter gap at 40 Hz is
/// under 2; a lost sample or two is absorbed, three in a row resets).
pub const GAP_RESET_SAMPLES: f64 = 3.0;
/// Servo outputs and attitude may be this many sample intervals from the gyro sample (the
/// streams are sent at the same rate, not in phase).
pub const SAMPLE_AGE_SAMPLES: f64 = 3.0;
/// Telemetry is stale after this many sample intervals without an admitted sample.
pub const STALE_SAMPLES: f64 = 5.0;
/// Intervals in the running median.
pub const INTERVAL_WINDOW: usize = 15;
/// Intervals needed before the measured one is used.
pub const MIN_INTERVALS: usize = 5;
/// Longest measured interval (s) that scales the limits (20 Hz).
pub const MAX_SCALED_INTERVAL_S: f64 = 0.05;

/// The limits in force (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkTiming {
    /// A gap between admitted gyro samples longer than this resets the estimators.
    pub gap_reset_s: f64,
    /// No admitted gyro sample for this long (local time): telemetry lost.
    pub stale_timeout_s: f64,
    /// Servo outputs / attitude further than this from the gyro sample are withheld.
    pub max_sample_age_s: f64,
}

/// Running median of the last [`INTERVAL_WINDOW`] sample intervals (s).
#[derive(Debug, Clone)]
pub struct SampleInterval {
    ring: [f64; INTERVAL_WINDOW],
    len: usize,
    next: usize,
}

impl Default for SampleInterval {
    fn default() -> Self {
        Self {
            ring: [0.0; INTERVAL_WINDOW],
            len: 0,
            next: 0,
        }
    }
}

impl SampleInterval {
    /// Take one interval (s); non-positive or non-finite ones are ignored.
    pub fn push(&mut self, dt_s: f64) {
        if !(dt_s > 0.0 && dt_s.is_finite()) {
            return;
        }
        self.ring[self.next] = dt_s;
        self.next = (self.next + 1) % INTERVAL_WINDOW;
        self.len = (self.len + 1).min(INTERVAL_WINDOW);
    }

    /// The median of the intervals held (s), once [`MIN_INTERVALS`] were taken.
    pub fn median_s(&self) -> Option<f64> {
        if self.len < MIN_INTERVALS {
            return None;
        }
        let mut v = [0.0; INTERVAL_WINDOW];
        v[..self.len].copy_from_slice(&self.ring[..self.len]);
        let v = &mut v[..self.len];
        v.sort_unstable_by(f64::total_cmp);
        Some(v[self.len / 2])
    }
}

/// The configured limits and the measured interval.
#[derive(Debug, Clone)]
pub struct Timing {
    configured: LinkTiming,
    interval: SampleInterval,
}

impl Timing {
    pub fn new(p: &CompanionParams) -> Self {
        Self {
            configured: LinkTiming {
                gap_reset_s: p.gap_reset_s,
                stale_timeout_s: p.stale_timeout_s,
                max_sample_age_s: p.max_sample_age_s,
            },
            interval: SampleInterval::default(),
        }
    }

    /// The interval (s) between two consecutive admitted gyro samples.
    pub fn on_interval(&mut self, dt_s: f64) {
        self.interval.push(dt_s);
    }

    /// The measured sample interval (s), if enough were seen.
    pub fn interval_s(&self) -> Option<f64> {
        self.interval.median_s()
    }

    /// The limits in force (see the module doc).
    pub fn effective(&self) -> LinkTiming {
        let c = self.configured;
        let Some(dt) = self.interval_s().filter(|&dt| dt <= MAX_SCALED_INTERVAL_S) else {
            return c;
        };
        LinkTiming {
            gap_reset_s: c.gap_reset_s.max(GAP_RESET_SAMPLES * dt),
            stale_timeout_s: c.stale_timeout_s.max(STALE_SAMPLES * dt),
            max_sample_age_s: c.max_sample_age_s.max(SAMPLE_AGE_SAMPLES * dt),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn timing() -> Timing {
        Timing::new(&CompanionParams::default())
    }

    #[test]
    fn the_median_ignores_a_single_gap_and_needs_a_few_intervals() {
        let mut s = SampleInterval::default();
        for _ in 0..MIN_INTERVALS - 1 {
            s.push(0.025);
        }
        assert_eq!(s.median_s(), None);
        s.push(0.5);
        assert_eq!(s.median_s(), Some(0.025));
        s.push(f64::NAN);
        s.push(-1.0);
        assert_eq!(s.median_s(), Some(0.025));
    }

    #[test]
    fn at_250_hz_and_before_any_measure_the_configured_limits_hold() {
        let mut t = timing();
        let c = t.effective();
        assert_eq!(c.gap_reset_s, 0.1);
        for _ in 0..50 {
            t.on_interval(0.004);
        }
        assert_eq!(t.effective(), c);
    }

    #[test]
    fn at_25_hz_the_limits_scale_and_at_1_hz_they_do_not() {
        let mut t = timing();
        for _ in 0..INTERVAL_WINDOW {
            t.on_interval(0.04);
        }
        let e = t.effective();
        assert!((e.gap_reset_s - 0.12).abs() < 1e-12, "{e:?}");
        assert!((e.max_sample_age_s - 0.12).abs() < 1e-12, "{e:?}");
        assert!((e.stale_timeout_s - 0.2).abs() < 1e-12, "{e:?}");
        for _ in 0..INTERVAL_WINDOW {
            t.on_interval(1.0);
        }
        assert_eq!(t.effective(), timing().effective());
    }
}
