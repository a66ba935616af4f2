//! In-flight self-calibration (`diagnosis.self_calibration`, `diagnose::selfcal`) inside the
//! seed-000 diagnoser: the fault estimate f̂ is synthetic (the model's error plus noise, then a
//! fault's signature), so what is tested is the diagnoser's learning and its freeze, not the
//! observer.
//!
//! The model error is one that the fixed ±20 % allowance cannot cover: the plant's roll
//! damping is 45 % weaker than the model's and its roll rate makes a yaw moment the model does
//! not have (a fifth of the roll damping's size), plus a constant pitch moment of 0.2 rad/s².
//! With the fixed allowance that alone is declared a fault; self-calibration (which learns the
//! damping and the constant moment) learns it in healthy flight, and learns nothing from a
//! fault once the residual has seen it.

use mavftc::diagnose::Element;
use mavftc::diagnose::{Diagnoser, Diagnosis, DiagnosisInput, DiagnosisParams, Seed000Diagnoser};
use mavftc::estimate::Estimate;
use mavftc::model::ControlModel;
use mavftc::params::RbfParams;
use mavftc::sitl::Airframe;
use mavftc::sitl::{SurfaceVec, Vec3};
use rand::{Rng, SeedableRng};

const DT_S: f64 = 0.004;
/// The first seconds of every flight are a calibration (as the companion's flight-phase
/// settle): learnt regardless of excursions, decisions discarded. Outside it every excursion
/// freezes learning, so a model error beyond the allowance at start is learnt only there.
const CALIBRATE_S: f64 = 20.0;

fn diagnoser(self_calibration: bool) -> (ControlModel, Seed000Diagnoser) {
    let m = ControlModel::from_airframe(&Airframe::cao2019());
    let p = DiagnosisParams {
        self_calibration,
        ..Default::default()
    };
    let d = Seed000Diagnoser::new(m, &[0.4363; 5], &p, &RbfParams::default()).expect("valid");
    (m, d)
}

/// The plant's error against the model's damping I⁻¹D (1/s; see the module doc), and its
/// constant moment error (rad/s²).
fn model_error(m: &ControlModel) -> (mavftc::sitl::Mat3, Vec3) {
    let d00 = m.damping_term(&Vec3::x())[0];
    let mut dd = mavftc::sitl::Mat3::zeros();
    dd[(0, 0)] = -0.45 * d00;
    dd[(2, 0)] = 0.2 * d00.abs();
    (dd, Vec3::new(0.0, 0.2, 0.0))
}

/// Fly `secs` of a three-axis manoeuvre; from `onset_s` the rudder is stuck at −0.3 rad (its
/// signature `B_4 (−0.3 − u_4)` added to f̂; at 90 s the command is near +0.23 rad). `each(t, diagnosis, diagnoser)` sees every step.
fn fly(
    m: &ControlModel,
    d: &mut Seed000Diagnoser,
    secs: f64,
    onset_s: f64,
    mut each: impl FnMut(f64, &Diagnosis, &Seed000Diagnoser),
) {
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let (dd, dc) = model_error(m);
    for k in 0..(secs / DT_S) as usize {
        let t = k as f64 * DT_S;
        let y = Vec3::new(
            0.8 * (1.1 * t).sin(),
            0.3 * (0.6 * t).cos(),
            0.2 * (0.9 * t).sin(),
        );
        let mut u = SurfaceVec::zeros();
        u[0] = 0.15 * (0.7 * t).sin();
        u[1] = -u[0];
        u[2] = 0.1 * (1.3 * t).sin();
        u[3] = u[2];
        u[4] = 0.25 * (0.5 * t + 1.0).sin();
        let mut f = dd * y + dc + Vec3::from_fn(|_, _| 0.05 * (rng.gen::<f64>() - 0.5));
        if t >= onset_s {
            f += m.b().column(4) * (-0.3 - u[4]);
        }
        let est = Estimate {
            fault_rad_s2: f,
            ..Default::default()
        };
        let inp = DiagnosisInput {
            t_s: t,
            estimate: &est,
            gyro_rad_s: y,
            surfaces_rad: u,
            attitude_rad: None,
        };
        d.set_calibrating(t < CALIBRATE_S);
        let out = d.step(&inp, DT_S);
        each(t, &out, d);
    }
}

/// Times (s) after the calibration at which a fault was declared (every such step).
fn detections(m: &ControlModel, d: &mut Seed000Diagnoser, secs: f64, onset_s: f64) -> Vec<f64> {
    let mut out = Vec::new();
    fly(m, d, secs, onset_s, |t, dg, _| {
        if dg.detected && t >= CALIBRATE_S {
            out.push(t);
        }
    });
    out
}

#[test]
fn a_model_error_beyond_the_fixed_allowance_alarms_without_self_calibration_and_is_learnt_with_it()
{
    let (m, mut off) = diagnoser(false);
    let d_off = detections(&m, &mut off, 120.0, f64::INFINITY);
    let (m, mut on) = diagnoser(true);
    let d_on = detections(&m, &mut on, 120.0, f64::INFINITY);
    let share = |d: &[f64]| d.len() as f64 * DT_S / (120.0 - CALIBRATE_S);
    eprintln!(
        "declared after the calibration: fixed allowance {:.0} % of the time, self-calibration {:.0} % (first at {:?})",
        100.0 * share(&d_off),
        100.0 * share(&d_on),
        d_on.first()
    );
    assert!(
        d_off.iter().any(|&t| t > 60.0),
        "the fixed allowance should not cover this error"
    );
    assert!(
        d_on.is_empty(),
        "learnt during the calibration: {:?}",
        d_on.first()
    );
    // What was learnt: the roll column of the damping error, within a tenth of its size.
    let cal = on.self_calibration().expect("on");
    let (dd, _) = model_error(&m);
    let learnt = cal.damping_error();
    let (got, want) = (learnt.column(0), dd.column(0));
    assert!((got - want).norm() < 0.1 * want.norm(), "{got} vs {want}");
}

#[test]
fn a_fault_is_detected_after_the_warm_up_and_never_learnt() {
    let (m, mut d) = diagnoser(true);
    let onset = 90.0;
    let (mut first, mut at_first, mut last) = (None, None, None);
    let mut blamed = None;
    fly(&m, &mut d, 100.0, onset, |t, dg, d| {
        let cal = d.self_calibration().expect("on");
        if t >= onset && dg.detected && first.is_none() {
            first = Some(t - onset);
            at_first = Some((cal.updates(), cal.damping_error()));
        }
        if dg.detected {
            blamed = dg.element;
        }
        last = Some((cal.updates(), cal.damping_error()));
    });
    let delay = first.expect("the stuck rudder is detected");
    eprintln!(
        "stuck rudder after a 90 s warm-up: {:.0} ms, {blamed:?}",
        delay * 1e3
    );
    assert!(delay < 0.25, "{delay}");
    assert_eq!(blamed, Some(Element::Surface(4)));
    // Frozen from the first excursion on: nothing learnt while the fault stands.
    assert_eq!(at_first, last, "learnt from the fault");
}
