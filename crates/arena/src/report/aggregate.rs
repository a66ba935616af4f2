//! Aggregation of one method's rows into named metrics (the keys of `summary.json`).
//!
//! Input: the rows of a bench and a method. Output: metric name → value (NaN when undefined,
//! e.g. a rate over no runs). Delays in ms, rates as fractions in [0, 1], false alarms per
//! simulated nominal hour, fault RMSE in rad/s², tracking RMSE in rad/s, attitude errors in
//! rad, µs per closed-loop step (wall clock). Detection, isolation and classification figures
//! are over fault runs (overall and per category of [`super::CATEGORIES`]); false alarms over
//! nominal runs; tracking and attitude figures over fault runs.

use super::CATEGORIES;
use crate::method::Method;
use crate::metrics::{mean, percentile, ratio};
use crate::runner::RunRow;
use std::collections::BTreeMap;

type Metrics = BTreeMap<String, f64>;

/// Delays (ms) of the detected runs among `rows`.
fn delays_ms(rows: &[&RunRow]) -> Vec<f64> {
    rows.iter()
        .filter_map(|r| r.delay_s)
        .map(|d| d * 1e3)
        .collect()
}

/// Fraction of true values among the defined ones.
fn accuracy(values: impl Iterator<Item = Option<bool>>) -> f64 {
    let v: Vec<bool> = values.flatten().collect();
    ratio(v.iter().filter(|&&b| b).count(), v.len())
}

/// Detection, false-alarm, isolation and classification figures over all runs.
fn detection(a: &mut Metrics, faults: &[&RunRow], nominal: &[&RunRow]) {
    let delays = delays_ms(faults);
    a.insert("detect_median_ms".into(), percentile(&delays, 50.0));
    a.insert("detect_p95_ms".into(), percentile(&delays, 95.0));
    a.insert("fault_runs".into(), faults.len() as f64);
    a.insert(
        "missed_rate".into(),
        ratio(
            faults.iter().filter(|r| r.delay_s.is_none()).count(),
            faults.len(),
        ),
    );
    let nominal_h: f64 = nominal.iter().map(|r| r.scenario.duration_s).sum::<f64>() / 3600.0;
    let fa: usize = nominal.iter().map(|r| r.false_alarms).sum();
    a.insert("nominal_hours".into(), nominal_h);
    a.insert("false_alarms".into(), fa as f64);
    a.insert(
        "false_alarms_per_h".into(),
        if nominal_h > 0.0 {
            fa as f64 / nominal_h
        } else {
            f64::NAN
        },
    );
    a.insert(
        "pre_onset_alarms".into(),
        faults.iter().map(|r| r.false_alarms).sum::<usize>() as f64,
    );
    a.insert(
        "isolation_accuracy".into(),
        accuracy(faults.iter().map(|r| r.isolated_ok)),
    );
    a.insert(
        "classification_accuracy".into(),
        accuracy(faults.iter().map(|r| r.classified_ok)),
    );
}

/// The same figures per fault category (categories without runs are absent).
fn per_category(a: &mut Metrics, faults: &[&RunRow]) {
    for cat in CATEGORIES {
        let c: Vec<&RunRow> = faults
            .iter()
            .copied()
            .filter(|r| r.scenario.category() == cat)
            .collect();
        if c.is_empty() {
            continue;
        }
        let d = delays_ms(&c);
        a.insert(format!("detect_median_ms_{cat}"), percentile(&d, 50.0));
        a.insert(format!("detect_p95_ms_{cat}"), percentile(&d, 95.0));
        a.insert(
            format!("missed_rate_{cat}"),
            ratio(c.iter().filter(|r| r.delay_s.is_none()).count(), c.len()),
        );
        a.insert(
            format!("isolation_accuracy_{cat}"),
            accuracy(c.iter().map(|r| r.isolated_ok)),
        );
        a.insert(
            format!("classification_accuracy_{cat}"),
            accuracy(c.iter().map(|r| r.classified_ok)),
        );
        let me: Vec<f64> = c
            .iter()
            .map(|r| r.magnitude_err)
            .filter(|e| e.is_finite())
            .collect();
        a.insert(format!("magnitude_error_{cat}"), mean(&me));
    }
}

/// Fault-estimate, tracking and attitude figures over fault runs.
fn tracking(a: &mut Metrics, faults: &[&RunRow]) {
    let fr: Vec<f64> = faults
        .iter()
        .map(|r| r.fault_rmse)
        .filter(|v| v.is_finite())
        .collect();
    a.insert("fault_rmse_rad_s2".into(), mean(&fr));
    let tr: Vec<f64> = faults.iter().map(|r| r.track_rmse).collect();
    let tc: Vec<f64> = faults.iter().map(|r| r.track_rmse_contrast).collect();
    a.insert("track_rmse_rad_s".into(), mean(&tr));
    a.insert("track_rmse_contrast_rad_s".into(), mean(&tc));
    a.insert("track_rmse_ratio".into(), mean(&tc) / mean(&tr));
    let pa: Vec<f64> = faults.iter().map(|r| r.peak_att_err_rad).collect();
    let pc: Vec<f64> = faults.iter().map(|r| r.peak_att_err_contrast_rad).collect();
    a.insert(
        "peak_att_err_rad".into(),
        pa.iter().cloned().fold(f64::NAN, f64::max),
    );
    a.insert(
        "peak_att_err_contrast_rad".into(),
        pc.iter().cloned().fold(f64::NAN, f64::max),
    );
    a.insert("peak_att_err_mean_rad".into(), mean(&pa));
}

/// Aggregate metrics of one method, keyed by metric name (JSON numbers; NaN → null).
pub fn aggregate(rows: &[RunRow], m: Method) -> BTreeMap<String, f64> {
    let mine: Vec<&RunRow> = rows.iter().filter(|r| r.method == m).collect();
    let faults: Vec<&RunRow> = mine
        .iter()
        .copied()
        .filter(|r| r.scenario.kind.is_some())
        .collect();
    let nominal: Vec<&RunRow> = mine
        .iter()
        .copied()
        .filter(|r| r.scenario.kind.is_none())
        .collect();
    let mut a = BTreeMap::new();
    detection(&mut a, &faults, &nominal);
    per_category(&mut a, &faults);
    tracking(&mut a, &faults);
    let steps: usize = mine.iter().map(|r| r.steps).sum();
    let ns: u128 = mine.iter().map(|r| r.wall_ns).sum();
    a.insert(
        "us_per_step".into(),
        if steps > 0 {
            ns as f64 / steps as f64 / 1e3
        } else {
            f64::NAN
        },
    );
    a
}
