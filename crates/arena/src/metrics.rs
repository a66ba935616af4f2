//! Scoring of one run and aggregation over runs.
//!
//! Inputs: the alarm times (s) of a flight (rising edges of `Diagnosis::detected`), the fault
//! onset (s, or none for a nominal flight). Outputs: the detection delay (s) and the number of
//! false alarms; percentiles of delays.
//!
//! Rules: an alarm before the onset is a false alarm, never a detection; the first alarm at or
//! after the onset is the detection (delay = alarm − onset); later alarms in the same run are
//! re-triggers of the same fault and not counted. In a nominal run every alarm is false.

/// Score of one run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Score {
    /// Detection delay (s), if detected.
    pub delay_s: Option<f64>,
    pub false_alarms: usize,
}

pub fn score(alarms_s: &[f64], onset_s: Option<f64>) -> Score {
    match onset_s {
        None => Score {
            delay_s: None,
            false_alarms: alarms_s.len(),
        },
        Some(o) => Score {
            // 1 ns tolerance: the alarm and the onset are both multiples of dt.
            delay_s: alarms_s
                .iter()
                .find(|&&t| t >= o - 1e-9)
                .map(|t| (t - o).max(0.0)),
            false_alarms: alarms_s.iter().filter(|&&t| t < o - 1e-9).count(),
        },
    }
}

/// Nearest-rank percentile (p in [0, 100]) of unsorted values; NaN when empty.
pub fn percentile(values: &[f64], p: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut v: Vec<f64> = values.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    let rank = ((p / 100.0) * v.len() as f64).ceil().max(1.0) as usize;
    v[rank.min(v.len()) - 1]
}

/// Fraction (NaN when the denominator is 0).
pub fn ratio(num: usize, den: usize) -> f64 {
    if den == 0 {
        f64::NAN
    } else {
        num as f64 / den as f64
    }
}

/// Mean (NaN when empty).
pub fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_detector_firing_120_ms_after_onset_scores_120_ms() {
        let s = score(&[3.12], Some(3.0));
        assert!((s.delay_s.unwrap() - 0.120).abs() < 1e-12);
        assert_eq!(s.false_alarms, 0);
    }

    #[test]
    fn firing_before_onset_is_a_false_alarm_not_a_detection() {
        let s = score(&[2.5], Some(3.0));
        assert_eq!(
            s,
            Score {
                delay_s: None,
                false_alarms: 1
            }
        );
        let s = score(&[2.5, 3.2, 4.0], Some(3.0));
        assert_eq!(s.false_alarms, 1);
        assert!((s.delay_s.unwrap() - 0.2).abs() < 1e-12);
        // Exactly at onset is a detection with zero delay.
        assert_eq!(score(&[3.0], Some(3.0)).delay_s, Some(0.0));
        // Nominal: every alarm is false.
        assert_eq!(
            score(&[1.0, 9.0], None),
            Score {
                delay_s: None,
                false_alarms: 2
            }
        );
    }

    #[test]
    fn percentiles_and_rates() {
        let v = [0.1, 0.5, 0.2, 0.4, 0.3];
        assert_eq!(percentile(&v, 50.0), 0.3);
        assert_eq!(percentile(&v, 95.0), 0.5);
        assert_eq!(percentile(&v, 0.0), 0.1);
        assert!(percentile(&[], 50.0).is_nan());
        assert_eq!(ratio(49, 50), 0.98);
        assert!(ratio(0, 0).is_nan());
        assert_eq!(mean(&[1.0, 2.0]), 1.5);
    }
}
