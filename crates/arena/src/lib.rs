//! # mavftc-arena — experiments and reports
//!
//! Owns: the arena ([`bench`], [`method`], [`suite`], [`flight`], [`runner`], [`metrics`],
//! [`report`], [`trace`]), the paper reproduction ([`reproduce`]), the loopback demo
//! ([`demo`]) and the one SVG plotting helper ([`plot`]).
//! Depends on `mavftc-core`, `mavftc-sitl` and `mavftc-link`; nothing in the product depends on
//! it (only the `mavftc` binary).
//!
//! The arena: a benchmark of diagnosis methods over a scenario matrix of faults, flown in
//! closed loop on the simulator.
//!
//! Input: [`BenchOptions`] (suite name or file, methods, threads, output folder, JSON switch,
//! run to trace) and a [`BenchSetup`] (airframe and parameters).
//! Output: a markdown table on stdout (or exactly one JSON object with `--json`, keyed by
//! method then metric), `runs.csv` (one row per run and method, sorted by run index, so
//! identical for any `--jobs`), `summary.json`, and SVG plots in the output folder.
//!
//! Methods: `rbf` (RBF observer → robust FTC, `Seed000Diagnoser` on its f̂), `highgain`
//! (high-gain observer → robust FTC, same diagnoser), `px4` (PX4 attitude rule on the contrast
//! controller's flight, which has no fault compensation). Every scenario also flies the
//! contrast controller (eq. 30) for the tracking ratio. See [`flight`] for the loop,
//! [`suite`] for the matrix, [`metrics`] for the scoring rules, [`runner`] for flying a suite,
//! [`report`] for the CSV, JSON, markdown and plots, [`bench`] for the command.
//!
//! Metrics per method: detection delay median and p95 (ms) overall and per category (stuck,
//! hard_over, float, loe50, loe20, gyro_bias, gyro_drift), missed-detection rate, false
//! alarms per simulated nominal flight-hour, isolation and classification accuracy (of the
//! settled verdict — the last diagnosis while detected — among detected runs), magnitude
//! error per kind, fault-estimate RMSE (rad/s², actuator faults, after onset), tracking RMSE
//! (rad/s) and peak attitude error (rad) with the method's FTC and with the contrast
//! controller, and µs per closed-loop step (observer + controller + allocator + diagnoser +
//! simulator; wall clock, not in the CSV).

pub mod bench;
pub mod demo;
pub mod flight;
pub mod method;
pub mod metrics;
pub mod plot;
pub mod report;
pub mod reproduce;
pub mod runner;
pub mod suite;
pub mod trace;

pub use bench::{run_bench, run_bench_with, BenchError, BenchOptions};
pub use method::{BenchSetup, Method};
pub use report::{
    aggregate, csv, delay_target, markdown, plot_delays, plot_example, summary_json, CATEGORIES,
};
pub use runner::{run_all, run_scenario, RunRow};
pub use trace::trace_csv;
