//! # mavftc-arena — experiments and reports
//!
//! Owns: the arena (this module, [`suite`], [`flight`], [`metrics`]), the paper reproduction
//! ([`reproduce`]), the loopback demo ([`demo`]) and the one SVG plotting helper ([`plot`]).
//! Depends on `mavftc-core`, `mavftc-sitl` and `mavftc-link`; nothing in the product depends on
//! it (only the `mavftc` binary).
//!
//! The arena: a benchmark of diagnosis methods over a scenario matrix of faults, flown in
//! closed loop on the simulator.
//!
//! Input: [`BenchArgs`] (suite name or file, methods, threads, output folder, JSON switch).
//! Output: a markdown table on stdout (or exactly one JSON object with `--json`, keyed by
//! method then metric), `runs.csv` (one row per run and method, sorted by run index, so
//! identical for any `--jobs`), `summary.json`, and SVG plots in the output folder.
//!
//! Methods: `rbf` (RBF observer → robust FTC, `Seed000Diagnoser` on its f̂), `highgain`
//! (high-gain observer → robust FTC, same diagnoser), `px4` (PX4 attitude rule on the contrast
//! controller's flight, which has no fault compensation). Every scenario also flies the
//! contrast controller (eq. 30) for the tracking ratio. See [`flight`] for the loop,
//! [`suite`] for the matrix, [`metrics`] for the scoring rules.
//!
//! Metrics per method: detection delay median and p95 (ms) overall and per category (stuck,
//! hard_over, float, loe50, loe20, gyro_bias, gyro_drift), missed-detection rate, false
//! alarms per simulated nominal flight-hour, isolation and classification accuracy (of the
//! settled verdict — the last diagnosis while detected — among detected runs), magnitude
//! error per kind, fault-estimate RMSE (rad/s², actuator faults, after onset), tracking RMSE
//! (rad/s) and peak attitude error (rad) with the method's FTC and with the contrast
//! controller, and µs per closed-loop step (observer + controller + allocator + diagnoser +
//! simulator; wall clock, not in the CSV).

pub mod demo;
pub mod flight;
pub mod metrics;
pub mod plot;
pub mod reproduce;
pub mod suite;

use crate::plot::{write_svg, Panel, Series};
use anyhow::{bail, Context, Result};
use flight::{fly, FlightSpec, LoopKind};
use mavftc_core::diagnose::{Diagnosis, DiagnosisParams, Element, FaultClass};
use mavftc_core::estimate::highgain::HighGainParams;
use mavftc_link::config::Config;
use mavftc_sitl::Airframe;
use metrics::{mean, percentile, ratio, score};
use serde_json::{Map, Value};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use suite::{FaultKind, Scenario, Suite};

/// `mavftc bench` arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct BenchArgs {
    /// Suite name (`quick`, `full`) or TOML file.
    #[arg(long, default_value = "quick")]
    pub suite: String,
    /// Comma-separated methods: rbf, highgain, px4.
    #[arg(long, default_value = "rbf,highgain,px4", value_delimiter = ',')]
    pub methods: Vec<String>,
    /// Worker threads (default: available cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Output folder (default out/bench/<suite>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print exactly one JSON object on stdout (files are still written).
    #[arg(long)]
    pub json: bool,
    /// Fly only run RUN of the suite (the `run` column of runs.csv) with each method and write
    /// its every step to `trace_RUN_<method>.csv` in the output folder (a post-mortem of one
    /// run: why it alarmed, or missed).
    #[arg(long, value_name = "RUN")]
    pub trace: Option<usize>,
}

/// A method of the bench.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Method {
    Rbf,
    HighGain,
    Px4,
}

impl Method {
    pub fn parse(s: &str) -> Option<Self> {
        match s.trim() {
            "rbf" => Some(Method::Rbf),
            "highgain" => Some(Method::HighGain),
            "px4" => Some(Method::Px4),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Method::Rbf => "rbf",
            Method::HighGain => "highgain",
            Method::Px4 => "px4",
        }
    }

    fn loop_kind(self) -> LoopKind {
        match self {
            Method::Rbf => LoopKind::Rbf,
            Method::HighGain => LoopKind::HighGain,
            Method::Px4 => LoopKind::Contrast,
        }
    }
}

/// Everything the bench needs besides the suite.
#[derive(Debug, Clone)]
pub struct BenchSetup {
    pub airframe: Airframe,
    pub config: Config,
    pub diagnosis: DiagnosisParams,
    pub highgain: HighGainParams,
}

impl Default for BenchSetup {
    fn default() -> Self {
        Self {
            airframe: Airframe::cao2019(),
            config: Config::default(),
            diagnosis: DiagnosisParams::default(),
            highgain: HighGainParams::default(),
        }
    }
}

/// Every step of one run flown by one method, as CSV (SI units, body FRD): true rates, f̂, the
/// true lumped term (plant minus model), the fault's own part, the diagnoser's statistic and
/// threshold (`f_norm` > `threshold` is above; for the residual detector ‖f̂_lp‖ and
/// ‖f̂_lp‖ − residual + σ + margin), attitude errors and the surface positions.
pub fn trace_csv(setup: &BenchSetup, suite: &Suite, s: &Scenario, m: Method) -> String {
    use std::fmt::Write;
    let mut tr = Vec::new();
    let _ = fly(
        &setup.airframe,
        &setup.config,
        &setup.diagnosis,
        &setup.highgain,
        &spec_of(s, suite),
        m.loop_kind(),
        Some(&mut tr),
    );
    let mut out = String::from(
        "t_s,p_rad_s,q_rad_s,r_rad_s,fhat_p,fhat_q,fhat_r,lumped_p,lumped_q,lumped_r,\
         ftrue_p,ftrue_q,ftrue_r,f_norm,threshold,detected,err_roll_rad,err_pitch_rad,err_yaw_rad",
    );
    for j in 0..setup.airframe.surfaces.len() {
        let _ = write!(out, ",u{j}_rad");
    }
    out.push('\n');
    for r in &tr {
        let _ = write!(
            out,
            "{:.4},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.t_s,
            r.rates[0],
            r.rates[1],
            r.rates[2],
            r.f_hat[0],
            r.f_hat[1],
            r.f_hat[2],
            r.lumped_true[0],
            r.lumped_true[1],
            r.lumped_true[2],
            r.f_true[0],
            r.f_true[1],
            r.f_true[2],
            r.residual,
            r.threshold,
            u8::from(r.detected),
            r.euler_err[0],
            r.euler_err[1],
            r.euler_err[2]
        );
        for j in 0..setup.airframe.surfaces.len() {
            let _ = write!(out, ",{}", r.surfaces[j]);
        }
        out.push('\n');
    }
    out
}

/// One (run, method) result.
#[derive(Debug, Clone)]
pub struct RunRow {
    pub scenario: Scenario,
    pub method: Method,
    pub delay_s: Option<f64>,
    pub false_alarms: usize,
    pub element: Option<Element>,
    pub class: Option<FaultClass>,
    pub isolated_ok: Option<bool>,
    pub classified_ok: Option<bool>,
    pub magnitude_est: f64,
    pub magnitude_err: f64,
    pub fault_rmse: f64,
    pub track_rmse: f64,
    pub track_rmse_contrast: f64,
    pub peak_att_err_rad: f64,
    pub peak_att_err_contrast_rad: f64,
    pub steps: usize,
    pub wall_ns: u128,
}

fn expected(s: &Scenario) -> Option<(Element, FaultClass)> {
    let k = s.kind?;
    let el = if k.is_gyro() {
        Element::Gyro(s.element)
    } else {
        Element::Surface(s.element)
    };
    let cl = match k {
        FaultKind::Stuck => FaultClass::Stuck,
        FaultKind::HardOver => FaultClass::HardOver,
        FaultKind::Float => FaultClass::Float,
        FaultKind::Loe => FaultClass::LossOfEffectiveness,
        FaultKind::GyroBias => FaultClass::GyroBias,
        FaultKind::GyroDrift => FaultClass::GyroDrift,
    };
    Some((el, cl))
}

/// The true magnitude in the unit of `Diagnosis::magnitude` (NaN when none).
fn true_magnitude(s: &Scenario, limit_rad: f64) -> f64 {
    match s.kind {
        Some(FaultKind::Stuck) | Some(FaultKind::GyroBias) | Some(FaultKind::GyroDrift) => {
            s.magnitude
        }
        Some(FaultKind::HardOver) => limit_rad.copysign(s.magnitude),
        Some(FaultKind::Loe) => 1.0 - s.magnitude,
        Some(FaultKind::Float) => 0.0,
        None => f64::NAN,
    }
}

fn spec_of(s: &Scenario, suite: &Suite) -> FlightSpec {
    FlightSpec {
        dt_s: suite.dt_s,
        duration_s: s.duration_s,
        seed: s.seed,
        sigma_rad_s2: s.sigma_rad_s2,
        gyro_noise_rad_s: s.gyro_noise_rad_s,
        mismatch: s.mismatch,
        fault: s.fault(),
        attitude_input: suite.attitude_input,
    }
}

/// Fly one scenario with every method (and the contrast loop), deterministically.
pub fn run_scenario(
    setup: &BenchSetup,
    suite: &Suite,
    s: &Scenario,
    methods: &[Method],
) -> Vec<RunRow> {
    let spec = spec_of(s, suite);
    let mut flights: BTreeMap<LoopKind, flight::FlightResult> = BTreeMap::new();
    let mut kinds: Vec<LoopKind> = methods.iter().map(|m| m.loop_kind()).collect();
    // The contrast flight serves the tracking ratio of fault runs (and px4); nominal runs
    // without px4 skip it (their contrast columns are NaN).
    if s.kind.is_some() || methods.contains(&Method::Px4) {
        kinds.push(LoopKind::Contrast);
    }
    kinds.sort();
    kinds.dedup();
    for k in kinds {
        flights.insert(
            k,
            fly(
                &setup.airframe,
                &setup.config,
                &setup.diagnosis,
                &setup.highgain,
                &spec,
                k,
                None,
            ),
        );
    }
    let (c_rmse, c_peak) = flights
        .get(&LoopKind::Contrast)
        .map_or((f64::NAN, f64::NAN), |c| {
            (c.track_rmse, c.peak_attitude_err)
        });
    let onset = s.kind.map(|_| s.onset_s);
    let limit = setup
        .airframe
        .surfaces
        .get(s.element)
        .map_or(f64::NAN, |x| x.limit_rad);
    methods
        .iter()
        .map(|&m| {
            let f = &flights[&m.loop_kind()];
            let sc = score(&f.alarms_s, onset);
            let verdict: Option<Diagnosis> = if sc.delay_s.is_some() {
                f.last_detected.or(f.first_after_onset)
            } else {
                None
            };
            let exp = expected(s);
            let (el, cl) = (
                verdict.and_then(|d| d.element),
                verdict.and_then(|d| d.class),
            );
            let isolated_ok = exp
                .filter(|_| verdict.is_some())
                .map(|(e, _)| el == Some(e));
            let classified_ok = exp
                .filter(|_| verdict.is_some())
                .map(|(_, c)| cl == Some(c));
            let mag = verdict.map_or(f64::NAN, |d| d.magnitude);
            let err = if isolated_ok == Some(true) && classified_ok == Some(true) {
                (mag - true_magnitude(s, limit)).abs()
            } else {
                f64::NAN
            };
            RunRow {
                scenario: *s,
                method: m,
                delay_s: sc.delay_s,
                false_alarms: sc.false_alarms,
                element: el,
                class: cl,
                isolated_ok,
                classified_ok,
                magnitude_est: mag,
                magnitude_err: err,
                fault_rmse: f.fault_rmse,
                track_rmse: f.track_rmse,
                track_rmse_contrast: c_rmse,
                peak_att_err_rad: f.peak_attitude_err,
                peak_att_err_contrast_rad: c_peak,
                steps: f.steps,
                wall_ns: f.wall_ns,
            }
        })
        .collect()
}

/// Fly every scenario on `jobs` threads; rows sorted by (run index, method).
pub fn run_all(
    setup: &BenchSetup,
    suite: &Suite,
    scenarios: &[Scenario],
    methods: &[Method],
    jobs: usize,
    progress: bool,
) -> Vec<RunRow> {
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let out: Mutex<Vec<RunRow>> = Mutex::new(Vec::with_capacity(scenarios.len() * methods.len()));
    let n = scenarios.len();
    std::thread::scope(|sc| {
        for _ in 0..jobs.max(1) {
            sc.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= n {
                    break;
                }
                let rows = run_scenario(setup, suite, &scenarios[i], methods);
                if let Ok(mut o) = out.lock() {
                    o.extend(rows);
                }
                let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                if progress && (d == n || d % (n / 100).max(1) == 0) {
                    eprint!("\rbench: {d}/{n} runs");
                    if d == n {
                        eprintln!();
                    }
                }
            });
        }
    });
    let mut rows = out.into_inner().unwrap_or_default();
    rows.sort_by_key(|r| (r.scenario.index, r.method));
    rows
}

fn el_text(e: Option<Element>) -> String {
    match e {
        Some(Element::Surface(j)) => format!("surface{j}"),
        Some(Element::Gyro(a)) => format!("gyro{a}"),
        Some(Element::Unknown) => "unknown".into(),
        None => String::new(),
    }
}

fn opt_bool(b: Option<bool>) -> &'static str {
    match b {
        Some(true) => "1",
        Some(false) => "0",
        None => "",
    }
}

/// The CSV of every run (deterministic: no wall-clock column).
pub fn csv(rows: &[RunRow]) -> String {
    let mut s = String::from(
        "run,method,category,kind,magnitude,element,onset_s,duration_s,sigma_rad_s2,gyro_noise_rad_s,mismatch,mm_inertia,mm_damping,mm_control,seed,\
         detected,delay_ms,false_alarms,isolated,classified,element_est,class_est,magnitude_est,magnitude_err,fault_rmse_rad_s2,\
         track_rmse_rad_s,track_rmse_contrast_rad_s,peak_att_err_rad,peak_att_err_contrast_rad\n",
    );
    for r in rows {
        let c = &r.scenario;
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            c.index,
            r.method.name(),
            c.category(),
            c.kind.map_or("none", |k| k.name()),
            c.magnitude,
            c.element,
            c.onset_s,
            c.duration_s,
            c.sigma_rad_s2,
            c.gyro_noise_rad_s,
            c.mismatch_level,
            c.mismatch.inertia,
            c.mismatch.damping,
            c.mismatch.control,
            c.seed,
            u8::from(r.delay_s.is_some()),
            r.delay_s.map_or(String::new(), |d| format!("{}", (d * 1e3 * 1e6).round() / 1e6)),
            r.false_alarms,
            opt_bool(r.isolated_ok),
            opt_bool(r.classified_ok),
            el_text(r.element),
            r.class.map_or(String::new(), |c| format!("{c:?}")),
            r.magnitude_est,
            r.magnitude_err,
            r.fault_rmse,
            r.track_rmse,
            r.track_rmse_contrast,
            r.peak_att_err_rad,
            r.peak_att_err_contrast_rad,
        );
    }
    s
}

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

/// Aggregate metrics of one method, keyed by metric name (JSON numbers; NaN → null).
pub fn aggregate(rows: &[RunRow], m: Method) -> BTreeMap<String, f64> {
    let mine: Vec<&RunRow> = rows.iter().filter(|r| r.method == m).collect();
    let faults: Vec<&&RunRow> = mine.iter().filter(|r| r.scenario.kind.is_some()).collect();
    let nominal: Vec<&&RunRow> = mine.iter().filter(|r| r.scenario.kind.is_none()).collect();
    let mut a = BTreeMap::new();
    let delays: Vec<f64> = faults
        .iter()
        .filter_map(|r| r.delay_s)
        .map(|d| d * 1e3)
        .collect();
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
    let iso: Vec<bool> = faults.iter().filter_map(|r| r.isolated_ok).collect();
    let cls: Vec<bool> = faults.iter().filter_map(|r| r.classified_ok).collect();
    a.insert(
        "isolation_accuracy".into(),
        ratio(iso.iter().filter(|&&b| b).count(), iso.len()),
    );
    a.insert(
        "classification_accuracy".into(),
        ratio(cls.iter().filter(|&&b| b).count(), cls.len()),
    );
    for cat in CATEGORIES {
        let c: Vec<&&RunRow> = faults
            .iter()
            .copied()
            .filter(|r| r.scenario.category() == cat)
            .collect();
        if c.is_empty() {
            continue;
        }
        let d: Vec<f64> = c
            .iter()
            .filter_map(|r| r.delay_s)
            .map(|d| d * 1e3)
            .collect();
        a.insert(format!("detect_median_ms_{cat}"), percentile(&d, 50.0));
        a.insert(format!("detect_p95_ms_{cat}"), percentile(&d, 95.0));
        a.insert(
            format!("missed_rate_{cat}"),
            ratio(c.iter().filter(|r| r.delay_s.is_none()).count(), c.len()),
        );
        let iso: Vec<bool> = c.iter().filter_map(|r| r.isolated_ok).collect();
        a.insert(
            format!("isolation_accuracy_{cat}"),
            ratio(iso.iter().filter(|&&b| b).count(), iso.len()),
        );
        let cls: Vec<bool> = c.iter().filter_map(|r| r.classified_ok).collect();
        a.insert(
            format!("classification_accuracy_{cat}"),
            ratio(cls.iter().filter(|&&b| b).count(), cls.len()),
        );
        let me: Vec<f64> = c
            .iter()
            .map(|r| r.magnitude_err)
            .filter(|e| e.is_finite())
            .collect();
        a.insert(format!("magnitude_error_{cat}"), mean(&me));
    }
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

fn num(v: f64) -> Value {
    serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number)
}

/// The JSON object: method → metric → value.
pub fn summary_json(aggs: &BTreeMap<Method, BTreeMap<String, f64>>) -> Value {
    let mut o = Map::new();
    for (m, a) in aggs {
        let mut mm = Map::new();
        for (k, v) in a {
            mm.insert(k.clone(), num(*v));
        }
        o.insert(m.name().into(), Value::Object(mm));
    }
    Value::Object(o)
}

fn f(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        "–".into()
    }
}

/// The markdown report; targets apply to `rbf` and unmet ones are marked ✗.
pub fn markdown(
    suite: &Suite,
    aggs: &BTreeMap<Method, BTreeMap<String, f64>>,
    runs: usize,
    wall_s: f64,
) -> String {
    let mut s = String::new();
    let g = |a: &BTreeMap<String, f64>, k: &str| a.get(k).copied().unwrap_or(f64::NAN);
    let _ = writeln!(
        s,
        "## mavftc bench — suite `{}` ({runs} runs, {wall_s:.1} s wall)\n",
        suite.name
    );
    let _ = writeln!(s, "| method | detect median ms | p95 ms | missed | FA / h (nominal h) | isolation | classification | fault RMSE rad/s² | track RMSE FTC / contrast rad/s | ratio | peak att. err FTC / contrast rad | µs/step |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|");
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
    let _ = writeln!(s, "\n### Per fault category (median / p95 ms, missed, isolation, classification, magnitude error)\n");
    let _ = writeln!(s, "| method | category | median ms | p95 ms | missed | isolation | classification | magnitude err |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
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
    let _ = writeln!(
        s,
        "\nTargets (rbf): stuck/hard-over/float/LOE ≥ 50 % median ≤ 100 ms, p95 ≤ 250 ms; LOE 20 % and gyro bias ≥ 0.05 rad/s ≤ 500 ms; \
         0 false alarms over ≥ 100 nominal hours with ±20 % mismatch; isolation ≥ 98 %. ✗ = not met. \
         Isolation/classification are of the settled verdict among detected runs; magnitude error in the kind's unit \
         (rad for stuck/hard-over, η for LOE, rad/s for gyro bias, rad/s² for drift)."
    );
    s
}

/// Empirical CDF of detection delays per method, and per category for rbf.
pub fn plot_delays(dir: &Path, rows: &[RunRow], methods: &[Method]) -> Result<PathBuf, String> {
    let cdf = |mut d: Vec<f64>| -> Vec<(f64, f64)> {
        d.sort_by(|a, b| a.total_cmp(b));
        let n = d.len().max(1) as f64;
        d.iter()
            .enumerate()
            .map(|(i, &x)| (x, (i + 1) as f64 / n))
            .collect()
    };
    let names: Vec<&'static str> = methods.iter().map(|m| m.name()).collect();
    let mut series = Vec::new();
    for (i, &m) in methods.iter().enumerate() {
        let d: Vec<f64> = rows
            .iter()
            .filter(|r| r.method == m)
            .filter_map(|r| r.delay_s)
            .map(|d| d * 1e3)
            .collect();
        series.push(Series {
            name: names[i],
            points: cdf(d),
        });
    }
    let mut cat_series = Vec::new();
    for cat in CATEGORIES {
        let d: Vec<f64> = rows
            .iter()
            .filter(|r| r.method == Method::Rbf && r.scenario.category() == cat)
            .filter_map(|r| r.delay_s)
            .map(|d| d * 1e3)
            .collect();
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
            Panel {
                title: "Detection delay, empirical CDF per method (detected runs)".into(),
                y_label: "fraction",
                series,
            },
            Panel {
                title: "rbf: detection delay CDF per fault category".into(),
                y_label: "fraction",
                series: cat_series,
            },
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
) -> Result<PathBuf, String> {
    let spec = spec_of(s, suite);
    let mut panels = Vec::new();
    for (k, name) in [(LoopKind::Rbf, "rbf"), (LoopKind::HighGain, "highgain")] {
        let mut tr = Vec::new();
        fly(
            &setup.airframe,
            &setup.config,
            &setup.diagnosis,
            &setup.highgain,
            &spec,
            k,
            Some(&mut tr),
        );
        let pts = |f: &dyn Fn(&flight::TraceRow) -> f64| {
            crate::plot::decimate(tr.iter().map(|r| (r.t_s, f(r))).collect(), 3000)
        };
        panels.push(Panel {
            title: format!(
                "{name}: ‖f̂‖ and ‖f_true‖ (rad/s²), fault {} on element {} at {} s",
                s.category(),
                s.element,
                s.onset_s
            ),
            y_label: "rad/s²",
            series: vec![
                Series {
                    name: "‖f̂‖",
                    points: pts(&|r| r.f_hat.norm()),
                },
                Series {
                    name: "‖f true‖",
                    points: pts(&|r| r.f_true.norm()),
                },
            ],
        });
        panels.push(Panel {
            title: format!("{name}: detection statistic and adaptive threshold"),
            y_label: "rad/s²",
            series: vec![
                Series {
                    name: "‖f̂_lp‖",
                    points: pts(&|r| r.residual),
                },
                Series {
                    name: "threshold",
                    points: pts(&|r| r.threshold.min(5.0)),
                },
                Series {
                    name: "detected",
                    points: pts(&|r| if r.detected { 1.0 } else { 0.0 }),
                },
            ],
        });
    }
    let p = dir.join("example_run.svg");
    write_svg(&p, "t (s)", &panels)?;
    Ok(p)
}

/// Entry point of `mavftc bench` (with the default airframe and parameters).
pub fn run_bench(args: &BenchArgs) -> Result<()> {
    run_bench_with(args, &BenchSetup::default())
}

/// `mavftc bench` with an explicit setup (airframe, parameters).
pub fn run_bench_with(args: &BenchArgs, setup: &BenchSetup) -> Result<()> {
    let suite = Suite::resolve(&args.suite)?;
    let mut methods = Vec::new();
    for m in &args.methods {
        match Method::parse(m) {
            Some(x) if !methods.contains(&x) => methods.push(x),
            Some(_) => {}
            None => bail!("--methods: unknown method `{m}` (known: rbf, highgain, px4)"),
        }
    }
    if methods.is_empty() {
        bail!("--methods: at least one method is required");
    }
    methods.sort();
    setup.diagnosis.validate()?;
    setup.highgain.validate()?;
    let jobs = match args.jobs {
        Some(0) => bail!("--jobs must be >= 1"),
        Some(j) => j,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/bench").join(&suite.name));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let scenarios = suite.scenarios();
    if let Some(run) = args.trace {
        let s = scenarios.iter().find(|s| s.index == run).with_context(|| {
            format!(
                "--trace {run}: suite `{}` has runs 0..{}",
                suite.name,
                scenarios.len()
            )
        })?;
        for &m in &methods {
            let path = out.join(format!("trace_{run}_{}.csv", m.name()));
            std::fs::write(&path, trace_csv(setup, &suite, s, m))
                .with_context(|| format!("writing {}", path.display()))?;
            println!("wrote {}", path.display());
        }
        return Ok(());
    }
    let t0 = std::time::Instant::now();
    let rows = run_all(setup, &suite, &scenarios, &methods, jobs, true);
    let wall_s = t0.elapsed().as_secs_f64();
    let aggs: BTreeMap<Method, BTreeMap<String, f64>> =
        methods.iter().map(|&m| (m, aggregate(&rows, m))).collect();
    let csv_path = out.join("runs.csv");
    std::fs::write(&csv_path, csv(&rows))
        .with_context(|| format!("writing {}", csv_path.display()))?;
    let js = summary_json(&aggs);
    let sum_path = out.join("summary.json");
    std::fs::write(&sum_path, serde_json::to_string_pretty(&js)?)
        .with_context(|| format!("writing {}", sum_path.display()))?;
    plot_delays(&out, &rows, &methods)
        .map_err(|e| anyhow::anyhow!("plotting into {}: {e}", out.display()))?;
    if let Some(first) = scenarios.iter().find(|s| s.kind.is_some()) {
        plot_example(&out, setup, &suite, first)
            .map_err(|e| anyhow::anyhow!("plotting into {}: {e}", out.display()))?;
    }
    if args.json {
        println!("{}", serde_json::to_string(&js)?);
    } else {
        print!("{}", markdown(&suite, &aggs, scenarios.len(), wall_s));
        println!(
            "\nwrote {}/runs.csv, summary.json, detection_delay_cdf.svg, example_run.svg",
            out.display()
        );
    }
    Ok(())
}
