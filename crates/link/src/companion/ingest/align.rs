//! Sample-time alignment of the gyro stream: source preference, duplicates, order, gaps and
//! reboots ([`Ingest::superseded`], [`Ingest::align`]), and the age of a servo or attitude
//! value against a gyro sample ([`age_us`]).
//!
//! Inputs: a gyro sample's source and local arrival time (s), its timestamp (µs, autopilot
//! clock). Outputs: drop or admit, the sample's `dt_s` (s) and whether the estimators must
//! reset (a gap longer than the `gap_reset_s` in force, [`super::timing`], judged before the
//! gap enters the measured interval); counted in the ingest [`Counters`](super::Counters) fields named in `ingest.rs`.

use super::Ingest;
use crate::mapping::GyroSource;

impl Ingest {
    /// Whether a sample from `source` at `now_s` yields to a better source seen within 1 s.
    pub(super) fn superseded(&mut self, source: GyroSource, now_s: f64) -> bool {
        match self.best_source {
            Some((best, seen)) if source > best && now_s - seen < 1.0 => {
                self.counters.superseded_source += 1;
                return true;
            }
            Some((best, _)) if source <= best => self.best_source = Some((source, now_s)),
            _ => self.best_source = Some((source, now_s)),
        }
        false
    }

    /// (dt_s, reset) of a sample at `time_us` after the last admitted one; None to drop it.
    pub(super) fn align(&mut self, time_us: u64) -> Option<(f64, bool)> {
        let Some(last) = self.last_gyro_us else {
            return Some((0.0, false));
        };
        if time_us == last {
            self.counters.duplicates += 1;
            return None;
        }
        if time_us < last {
            if last - time_us > 10_000_000 {
                // Autopilot rebooted (its clock restarted): start again.
                self.counters.gap_resets += 1;
                return Some((0.0, true));
            }
            self.counters.out_of_order += 1;
            return None;
        }
        let dt = (time_us - last) as f64 * 1e-6;
        let gap_reset_s = self.timing.effective().gap_reset_s;
        self.timing.on_interval(dt);
        if dt > gap_reset_s {
            self.counters.gap_resets += 1;
            return Some((0.0, true));
        }
        Some((dt, false))
    }
}

/// |`sample_us` − `value_us`| (µs); a value below 2³² µs is compared modulo 2³² (the 32-bit
/// `time_usec` of SERVO_OUTPUT_RAW wraps every 71.6 min).
pub(super) fn age_us(sample_us: u64, value_us: u64) -> f64 {
    if value_us <= u32::MAX as u64 {
        ((sample_us as u32).wrapping_sub(value_us as u32) as i32 as f64).abs()
    } else {
        (sample_us as f64 - value_us as f64).abs()
    }
}
