//! The bench's SVG plots, written into the output folder.
//!
//! [`plot_delays`]: empirical CDF of detection delays (ms) per method, and per fault category
//! for rbf (detected runs only). [`plot_example`]: one traced run (the caller picks it; the
//! bench uses the first fault run), flown with rbf and highgain: ‖f̂‖ against ‖f_true‖
//! (rad/s²), and the detection statistic against its threshold (clipped at 5 rad/s²) with the
//! detected flag, against t (s).

use super::CATEGORIES;
use crate::flight::{FlightError, LoopKind, TraceRow};
use crate::method::{BenchSetup, Method};
use crate::plot::{series, write_svg, Panel, PlotError, Series};
use crate::runner::{fly_scenario, RunRow};
use crate::suite::{Scenario, Suite};
use std::path::{Path, PathBuf};

/// Why a bench plot was not written.
#[derive(Debug, thiserror::Error)]
pub enum BenchPlotError {
    #[error(transparent)]
    Plot(#[from] PlotError),
    #[error(transparent)]
    Flight(#[from] FlightError),
}

/// The empirical CDF of `d`: (value, fraction of values ≤ it).
fn cdf(mut d: Vec<f64>) -> Vec<(f64, f64)> {
    d.sort_by(|a, b| a.total_cmp(b));
    let n = d.len().max(1) as f64;
    d.iter()
        .enumerate()
        .map(|(i, &x)| (x, (i + 1) as f64 / n))
        .collect()
}

/// Detection delays (ms) of the rows that `keep`.
fn delays_ms(rows: &[RunRow], keep: impl Fn(&RunRow) -> bool) -> Vec<f64> {
    rows.iter()
        .filter(|r| keep(r))
        .filter_map(|r| r.delay_s)
        .map(|d| d * 1e3)
        .collect()
}

/// Empirical CDF of detection delays per method, and per category for rbf.
pub fn plot_delays(dir: &Path, rows: &[RunRow], methods: &[Method]) -> Result<PathBuf, PlotError> {
    let series_m: Vec<Series> = methods
        .iter()
        .map(|&m| Series {
            name: m.name(),
            points: cdf(delays_ms(rows, |r| r.method == m)),
        })
        .collect();
    let mut cat_series = Vec::new();
    for cat in CATEGORIES {
        let d = delays_ms(rows, |r| {
            r.method == Method::Rbf && r.scenario.category() == cat
        });
        if !d.is_empty() {
            cat_series.push(Series {
                name: cat,
                points: cdf(d),
            });
        }
    }
    let p = dir.join("detection_delay_cdf.svg");
    write_svg(
        &p,
        "detection delay (ms)",
        &[
            Panel::new(
                "Detection delay, empirical CDF per method (detected runs)",
                "fraction",
                series_m,
            ),
            Panel::new(
                "rbf: detection delay CDF per fault category",
                "fraction",
                cat_series,
            ),
        ],
    )?;
    Ok(p)
}

/// Time series of one traced run (the first fault run): f̂ vs the true lumped fault, and the
/// residual against its threshold, for rbf and highgain.
pub fn plot_example(
    dir: &Path,
    setup: &BenchSetup,
    suite: &Suite,
    s: &Scenario,
) -> Result<PathBuf, BenchPlotError> {
    let mut panels = Vec::new();
    for (k, name) in [(LoopKind::Rbf, "rbf"), (LoopKind::HighGain, "highgain")] {
        let mut tr = Vec::new();
        fly_scenario(setup, suite, s, k, Some(&mut tr))?;
        let ts =
            |n: &'static str, y: &dyn Fn(&TraceRow) -> f64| series(n, &tr, 3000, |r| (r.t_s, y(r)));
        panels.push(Panel::new(
            format!(
                "{name}: ‖f̂‖ and ‖f_true‖ (rad/s²), fault {} on element {} at {} s",
                s.category(),
                s.element,
                s.onset_s
            ),
            "rad/s²",
            vec![
                ts("‖f̂‖", &|r| r.f_hat.norm()),
                ts("‖f true‖", &|r| r.f_true.norm()),
            ],
        ));
        panels.push(Panel::new(
            format!("{name}: detection statistic and adaptive threshold"),
            "rad/s²",
            vec![
                ts("‖f̂_lp‖", &|r| r.residual),
                ts("threshold", &|r| r.threshold.min(5.0)),
                ts("detected", &|r| if r.detected { 1.0 } else { 0.0 }),
            ],
        ));
    }
    let p = dir.join("example_run.svg");
    write_svg(&p, "t (s)", &panels)?;
    Ok(p)
}
