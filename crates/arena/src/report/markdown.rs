//! The markdown report of `mavftc bench` (stdout without `--json`).
//!
//! Input: the suite, the aggregates per method (see [`super::aggregate`]), the number of runs
//! and the wall time (s). Output: a table of the overall figures per method, a table per
//! fault category, and the targets. Targets apply to `rbf`; unmet ones are marked ✗.

use super::{delay_target, CATEGORIES};
use crate::method::Method;
use crate::suite::Suite;
use std::collections::BTreeMap;
use std::fmt::Write as _;

type Aggregates = BTreeMap<Method, BTreeMap<String, f64>>;

/// Metric `k` of `a`, NaN when absent.
fn g(a: &BTreeMap<String, f64>, k: &str) -> f64 {
    a.get(k).copied().unwrap_or(f64::NAN)
}

fn f(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        "–".into()
    }
}

/// The markdown report; targets apply to `rbf` and unmet ones are marked ✗.
pub fn markdown(suite: &Suite, aggs: &Aggregates, runs: usize, wall_s: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "## mavftc bench — suite `{}` ({runs} runs, {wall_s:.1} s wall)\n",
        suite.name
    );
    let _ = writeln!(s, "| method | detect median ms | p95 ms | missed | FA / h (nominal h) | isolation | classification | fault RMSE rad/s² | track RMSE FTC / contrast rad/s | ratio | peak att. err FTC / contrast rad | µs/step |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    overall_rows(&mut s, aggs);
    let _ = writeln!(s, "\n### Per fault category (median / p95 ms, missed, isolation, classification, magnitude error)\n");
    let _ = writeln!(s, "| method | category | median ms | p95 ms | missed | isolation | classification | magnitude err |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    category_rows(&mut s, aggs);
    let _ = writeln!(
        s,
        "\nTargets (rbf): stuck/hard-over/float/LOE ≥ 50 % median ≤ 100 ms, p95 ≤ 250 ms; LOE 20 % and gyro bias ≥ 0.05 rad/s ≤ 500 ms; \
         0 false alarms over ≥ 100 nominal hours with ±20 % mismatch; isolation ≥ 98 %. ✗ = not met. \
         Isolation/classification are of the settled verdict among detected runs; magnitude error in the kind's unit \
         (rad for stuck/hard-over, η for LOE, rad/s for gyro bias, rad/s² for drift)."
    );
    s
}

/// One row per method: the overall figures.
fn overall_rows(s: &mut String, aggs: &Aggregates) {
    for (m, a) in aggs {
        let rbf = *m == Method::Rbf;
        let fa = g(a, "false_alarms_per_h");
        let h = g(a, "nominal_hours");
        let fa_mark = if rbf && fa > 0.0 {
            " ✗"
        } else if rbf && h < 100.0 {
            " (target needs ≥ 100 h)"
        } else {
            ""
        };
        let iso = g(a, "isolation_accuracy");
        let iso_mark = if rbf && !(iso >= 0.98) { " ✗" } else { "" };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {}% | {}{fa_mark} ({}) | {}%{iso_mark} | {}% | {} | {} / {} | {} | {} / {} | {} |",
            m.name(),
            f(g(a, "detect_median_ms"), 0),
            f(g(a, "detect_p95_ms"), 0),
            f(100.0 * g(a, "missed_rate"), 1),
            f(fa, 2),
            f(h, 2),
            f(100.0 * iso, 1),
            f(100.0 * g(a, "classification_accuracy"), 1),
            f(g(a, "fault_rmse_rad_s2"), 3),
            f(g(a, "track_rmse_rad_s"), 4),
            f(g(a, "track_rmse_contrast_rad_s"), 4),
            f(g(a, "track_rmse_ratio"), 2),
            f(g(a, "peak_att_err_rad"), 3),
            f(g(a, "peak_att_err_contrast_rad"), 3),
            f(g(a, "us_per_step"), 2),
        );
    }
}

/// One row per (method, category with runs); delay targets marked for rbf.
fn category_rows(s: &mut String, aggs: &Aggregates) {
    for (m, a) in aggs {
        for cat in CATEGORIES {
            if !a.contains_key(&format!("missed_rate_{cat}")) {
                continue;
            }
            let med = g(a, &format!("detect_median_ms_{cat}"));
            let p95 = g(a, &format!("detect_p95_ms_{cat}"));
            let (mm, pm) = match (m, delay_target(cat)) {
                (Method::Rbf, Some((tm, tp))) => (
                    if med <= tm {
                        String::new()
                    } else {
                        format!(" ✗ (≤ {tm})")
                    },
                    match tp {
                        Some(tp) if !(p95 <= tp) => format!(" ✗ (≤ {tp})"),
                        _ => String::new(),
                    },
                ),
                _ => (String::new(), String::new()),
            };
            let _ = writeln!(
                s,
                "| {} | {cat} | {}{mm} | {}{pm} | {}% | {}% | {}% | {} |",
                m.name(),
                f(med, 0),
                f(p95, 0),
                f(100.0 * g(a, &format!("missed_rate_{cat}")), 1),
                f(100.0 * g(a, &format!("isolation_accuracy_{cat}")), 1),
                f(100.0 * g(a, &format!("classification_accuracy_{cat}")), 1),
                f(g(a, &format!("magnitude_error_{cat}")), 3),
            );
        }
    }
}
