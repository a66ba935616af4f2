//! The bench's reports: `runs.csv` ([`csv`]), the per-method aggregates ([`aggregate`]),
//! `summary.json` and `--json` ([`summary_json`]), the markdown table ([`markdown`]) and the
//! SVG plots ([`plot_delays`], [`plot_example`]).
//!
//! Categories (in table order) and rbf's delay targets (ms) are defined here, once.

mod aggregate;
mod csv;
mod json;
mod markdown;
mod plots;

pub use aggregate::aggregate;
pub use csv::csv;
pub use json::summary_json;
pub use markdown::markdown;
pub use plots::{plot_delays, plot_example, BenchPlotError};

/// Categories with targets, in table order.
pub const CATEGORIES: [&str; 7] = [
    "stuck",
    "hard_over",
    "float",
    "loe50",
    "loe20",
    "gyro_bias",
    "gyro_drift",
];

/// Delay targets for `rbf` (median ms, p95 ms).
pub fn delay_target(category: &str) -> Option<(f64, Option<f64>)> {
    match category {
        "stuck" | "hard_over" | "float" | "loe50" => Some((100.0, Some(250.0))),
        "loe20" | "gyro_bias" => Some((500.0, None)),
        _ => None,
    }
}
