//! Flying a suite: every scenario with every method (and the contrast loop), scored.
//!
//! Inputs: a [`BenchSetup`], the [`Suite`] (its dt_s and attitude switch), its [`Scenario`]s
//! and the methods. Output: one [`RunRow`] per (run, method), sorted by (run index, method),
//! identical for any number of worker threads; or the first [`FlightError`] (by run index).
//!
//! Scoring (see [`crate::metrics`]): the detection delay, false alarms and their exposure from
//! the alarm times, under the suite's `max_delay_s` (a later detection is a miss) and the
//! method's arming time ([`armed_after_s`]: time before it is not exposure); the verdict is
//! the settled diagnosis (the last one while detected, else the one at the first alarm after
//! the onset) of a run detected in time, judged against the scenario's true element and class
//! (`isolated_ok` / `classified_ok` are None for a missed run: the aggregate counts those as
//! wrong in `isolation_accuracy` and leaves them out of `isolation_given_detected`); the
//! magnitude error (in the unit of `Diagnosis::magnitude`) only when both are right.

use crate::flight::{self, fly, Airframes, FlightError, FlightResult, FlightSpec, LoopKind};
use crate::method::{BenchSetup, Method};
use crate::metrics::{score, Rules};
use crate::suite::{FaultKind, Floor, Scenario, Suite};
use mavftc_core::build::DiagnoserKind;
use mavftc_core::diagnose::{Diagnosis, Element, FaultClass};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

/// One (run, method) result.
#[derive(Debug, Clone)]
pub struct RunRow {
    pub scenario: Scenario,
    pub method: Method,
    /// Detection delay (s) within the suite's `max_delay_s`; None when missed.
    pub delay_s: Option<f64>,
    /// Delay (s) of a first alarm after the onset later than `max_delay_s` (scored a miss).
    pub late_detection_s: Option<f64>,
    /// Alarms of a nominal run, or before the onset of a fault run.
    pub false_alarms: usize,
    /// Time (s) over which `false_alarms` were counted (armed, and before any onset).
    pub exposure_s: f64,
    pub element: Option<Element>,
    pub class: Option<FaultClass>,
    /// Whether the verdict named the true element; None for nominal and missed runs.
    pub isolated_ok: Option<bool>,
    /// Whether the verdict named the true class; None for nominal and missed runs.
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

/// The flight of scenario `s` of `suite`.
pub(crate) fn spec_of(s: &Scenario, suite: &Suite) -> FlightSpec {
    FlightSpec {
        dt_s: suite.dt_s,
        duration_s: s.duration_s,
        seed: s.seed,
        sigma_rad_s2: s.sigma_rad_s2,
        gyro_noise_rad_s: s.gyro_noise_rad_s,
        mismatch: s.mismatch,
        plant_perturbation: s.plant_perturbation,
        manoeuvre: s.manoeuvre,
        fault: s.fault(),
        attitude_input: suite.attitude_input,
        telemetry_hz: s.telemetry_hz,
        sensor_latency_s: s.sensor_latency_s,
        turbulence_w20_m_s: s.turbulence_w20_m_s,
        turbulence_modulation: s.turbulence_modulation,
        servo_deadband_rad: s.servo_deadband_rad,
        adaptive_floor: suite.floor == Floor::Adaptive,
        calibration_s: suite.calibration_s,
    }
}

/// Fly scenario `s` once with `kind` (no trace).
pub(crate) fn fly_scenario(
    setup: &BenchSetup,
    suite: &Suite,
    s: &Scenario,
    kind: LoopKind,
    trace: Option<&mut Vec<flight::TraceRow>>,
) -> Result<FlightResult, FlightError> {
    fly(
        Airframes {
            model: &setup.airframe,
            plant: setup.plant_airframe.as_ref().unwrap_or(&setup.airframe),
        },
        &setup.config,
        &setup.diagnosis,
        &setup.highgain,
        &spec_of(s, suite),
        kind,
        trace,
    )
}

/// The loops flown for one scenario: the methods' own, plus the contrast flight, which serves
/// the tracking ratio of fault runs (and px4); nominal runs without px4 skip it (their
/// contrast columns are NaN).
fn loops_of(s: &Scenario, methods: &[Method]) -> Vec<LoopKind> {
    let mut kinds: Vec<LoopKind> = methods.iter().map(|m| m.loop_kind()).collect();
    if s.kind.is_some() || methods.contains(&Method::Px4) {
        kinds.push(LoopKind::Contrast);
    }
    kinds.sort();
    kinds.dedup();
    kinds
}

/// The time after reset (s) at which method `m`'s detector is armed: the seed-000
/// diagnoser's `diagnosis.arm_s` (rbf, highgain; it decides nothing before), 0 for the PX4
/// rule (no arming delay).
pub fn armed_after_s(setup: &BenchSetup, m: Method) -> f64 {
    match m.loop_kind().diagnoser() {
        DiagnoserKind::Seed000 => setup.diagnosis.arm_s,
        DiagnoserKind::Px4Rule => 0.0,
    }
}

/// The scoring rules of method `m` in `suite`: armed after the diagnoser's own arming and
/// after the suite's calibration window, whichever is later.
pub fn rules_of(setup: &BenchSetup, suite: &Suite, m: Method) -> Rules {
    Rules {
        max_delay_s: suite.max_delay_s,
        armed_after_s: armed_after_s(setup, m).max(suite.calibration_s),
    }
}

/// Score method `m`'s flight `f` of scenario `s` under `rules`; `contrast` = (tracking RMSE,
/// peak attitude error) of the contrast flight (NaN when not flown), `limit` the element's
/// position limit.
fn score_row(
    s: &Scenario,
    (m, rules): (Method, Rules),
    f: &FlightResult,
    contrast: (f64, f64),
    limit: f64,
) -> RunRow {
    let sc = score(&f.alarms_s, s.kind.map(|_| s.onset_s), s.duration_s, &rules);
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
        late_detection_s: sc.late_detection_s,
        false_alarms: sc.false_alarms,
        exposure_s: sc.exposure_s,
        element: el,
        class: cl,
        isolated_ok,
        classified_ok,
        magnitude_est: mag,
        magnitude_err: err,
        fault_rmse: f.fault_rmse,
        track_rmse: f.track_rmse,
        track_rmse_contrast: contrast.0,
        peak_att_err_rad: f.peak_attitude_err,
        peak_att_err_contrast_rad: contrast.1,
        steps: f.steps,
        wall_ns: f.wall_ns,
    }
}

/// Fly one scenario with every method (and the contrast loop), deterministically.
pub fn run_scenario(
    setup: &BenchSetup,
    suite: &Suite,
    s: &Scenario,
    methods: &[Method],
) -> Result<Vec<RunRow>, FlightError> {
    let mut flights: BTreeMap<LoopKind, FlightResult> = BTreeMap::new();
    for k in loops_of(s, methods) {
        flights.insert(k, fly_scenario(setup, suite, s, k, None)?);
    }
    let contrast = flights
        .get(&LoopKind::Contrast)
        .map_or((f64::NAN, f64::NAN), |c| {
            (c.track_rmse, c.peak_attitude_err)
        });
    let limit = setup
        .airframe
        .surfaces
        .get(s.element)
        .map_or(f64::NAN, |x| x.limit_rad);
    Ok(methods
        .iter()
        .map(|&m| {
            let rules = rules_of(setup, suite, m);
            // Every method's loop is in `loops_of`, so the flight exists.
            score_row(s, (m, rules), &flights[&m.loop_kind()], contrast, limit)
        })
        .collect())
}

/// Fly every scenario on `jobs` threads; rows sorted by (run index, method). A flight that
/// cannot be flown stops the bench: the error of the lowest run index among those flown.
pub fn run_all(
    setup: &BenchSetup,
    suite: &Suite,
    scenarios: &[Scenario],
    methods: &[Method],
    jobs: usize,
    progress: bool,
) -> Result<Vec<RunRow>, FlightError> {
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let out: Mutex<Vec<RunRow>> = Mutex::new(Vec::with_capacity(scenarios.len() * methods.len()));
    let errors: Mutex<Vec<(usize, FlightError)>> = Mutex::new(Vec::new());
    let n = scenarios.len();
    std::thread::scope(|sc| {
        for _ in 0..jobs.max(1) {
            sc.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= n || failed.load(Ordering::Relaxed) {
                    break;
                }
                match run_scenario(setup, suite, &scenarios[i], methods) {
                    Ok(rows) => {
                        if let Ok(mut o) = out.lock() {
                            o.extend(rows);
                        }
                    }
                    Err(e) => {
                        failed.store(true, Ordering::Relaxed);
                        if let Ok(mut errs) = errors.lock() {
                            errs.push((i, e));
                        }
                        break;
                    }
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
    let mut errors = errors.into_inner().unwrap_or_default();
    errors.sort_by_key(|(i, _)| *i);
    if let Some((_, e)) = errors.into_iter().next() {
        return Err(e);
    }
    let mut rows = out.into_inner().unwrap_or_default();
    rows.sort_by_key(|r| (r.scenario.index, r.method));
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::suite::QUICK_TOML;

    /// The quick suite and its first fault run (stuck surface 0 at 0.2 rad, onset 2.6 s, 5 s).
    fn quick_stuck() -> (Suite, Scenario) {
        let suite = Suite::from_toml_str(QUICK_TOML, "quick").expect("shipped suite");
        let s = suite.scenarios()[0];
        assert_eq!((s.kind, s.element), (Some(FaultKind::Stuck), 0));
        (suite, s)
    }

    /// A flight whose alarms are `alarms_s`, every verdict the right one for `s`.
    fn flight(s: &Scenario, alarms_s: Vec<f64>) -> FlightResult {
        let (el, cl) = expected(s).expect("a fault run");
        let d = Diagnosis {
            detected: true,
            element: Some(el),
            class: Some(cl),
            magnitude: s.magnitude,
            ..Diagnosis::default()
        };
        let after = alarms_s.iter().any(|&t| t >= s.onset_s);
        FlightResult {
            alarms_s,
            last_detected: after.then_some(d),
            first_after_onset: after.then_some(d),
            fault_rmse: 0.0,
            track_rmse: 0.0,
            peak_attitude_err: 0.0,
            steps: 1,
            wall_ns: 0,
        }
    }

    #[test]
    fn arming_time_comes_from_the_method_s_diagnoser() {
        let setup = BenchSetup::default();
        assert_eq!(armed_after_s(&setup, Method::Rbf), setup.diagnosis.arm_s);
        assert_eq!(
            armed_after_s(&setup, Method::HighGain),
            setup.diagnosis.arm_s
        );
        assert_eq!(armed_after_s(&setup, Method::Px4), 0.0);
    }

    #[test]
    fn a_late_detection_is_a_miss_with_no_verdict() {
        let (suite, s) = quick_stuck();
        let setup = BenchSetup::default();
        let rules = Rules {
            max_delay_s: 0.5,
            ..rules_of(&setup, &suite, Method::Rbf)
        };
        let nan = (f64::NAN, f64::NAN);
        let late = score_row(&s, (Method::Rbf, rules), &flight(&s, vec![3.4]), nan, 0.4);
        assert_eq!(
            (late.delay_s, late.isolated_ok, late.classified_ok),
            (None, None, None)
        );
        assert!((late.late_detection_s.unwrap_or(f64::NAN) - 0.8).abs() < 1e-9);
        let timely = score_row(&s, (Method::Rbf, rules), &flight(&s, vec![2.7]), nan, 0.4);
        assert_eq!(
            (timely.isolated_ok, timely.classified_ok),
            (Some(true), Some(true))
        );
        assert!((timely.delay_s.unwrap_or(f64::NAN) - 0.1).abs() < 1e-9);
        // Pre-onset exposure: from arming (2 s) to the onset (2.6 s).
        assert!((timely.exposure_s - (s.onset_s - setup.diagnosis.arm_s)).abs() < 1e-9);
    }

    /// A method whose parts cannot be built from its parameters is an error for the bench,
    /// never a flight with defaults in their place.
    #[test]
    fn a_method_that_fails_to_build_is_an_error() {
        let (suite, s) = quick_stuck();
        let mut setup = BenchSetup::default();
        setup.highgain.a1 = -1.0;
        match run_scenario(&setup, &suite, &s, &[Method::HighGain]) {
            Err(FlightError::Build { .. }) => {}
            other => panic!("expected a build error, got {other:?}"),
        }
        // The other methods are unaffected by the high-gain parameters.
        assert!(run_scenario(&setup, &suite, &s, &[Method::Rbf]).is_ok());
    }

    /// A plant airframe other than the model's is what the simulator flies: a plant whose
    /// ailerons are twice as effective tracks differently from the model's own airframe.
    #[test]
    fn a_plant_airframe_is_flown_instead_of_the_model() {
        let (suite, s) = quick_stuck();
        let setup = BenchSetup::default();
        let mut plant = setup.airframe.clone();
        for sf in plant.surfaces.iter_mut().take(2) {
            sf.cl_per_rad = sf.cl_per_rad.map(|c| 2.0 * c);
        }
        let other = BenchSetup {
            plant_airframe: Some(plant),
            ..setup.clone()
        };
        let a = run_scenario(&setup, &suite, &s, &[Method::Rbf]).expect("flies");
        let b = run_scenario(&other, &suite, &s, &[Method::Rbf]).expect("flies");
        assert!(
            (a[0].track_rmse - b[0].track_rmse).abs() > 1e-6,
            "{} vs {}",
            a[0].track_rmse,
            b[0].track_rmse
        );
    }
}
