//! A gyro bias isolated from the model residual when the attitude integrates the same gyro
//! (as ArduPilot's EKF and DCM AHRS do), so the attitude-based gyro monitor sees nothing.
//!
//! The built-in simulator (real actuators, disturbance σ = 0.1 rad/s², gyro noise
//! 0.002 rad/s) flies the gentle three-axis reference of `mavftc::arena::flight` closed loop:
//! RBF observer → robust FTC → allocator, all on the measured (biased) gyro, so the loop
//! drives the *measured* rate to its demand and the true rate is off by −b. The diagnoser
//! (`Seed000Diagnoser`, default parameters) gets the gyro, the servo-model positions and an
//! attitude built here by integrating the measured gyro (quaternion propagation from the
//! true initial attitude). Units: s, rad, rad/s, rad/s²; body FRD.

use mavftc::arena::flight::{reference, reference_euler};
use mavftc::config::Config;
use mavftc::diagnose::{Diagnosis, DiagnosisInput, DiagnosisParams, Element, FaultClass};
use mavftc::estimate::Sample;
use mavftc::kinematics::{euler_from_quat, propagate};
use mavftc::model::ControlModel;
use mavftc::sitl::actuator::{ActuatorBank, ActuatorModel};
use mavftc::sitl::disturbance::DisturbanceConfig;
use mavftc::sitl::fault::{Fault, FaultSpec, GyroFault};
use mavftc::sitl::profile::Profile;
use mavftc::sitl::sim::{SimConfig, Simulator};
use mavftc::sitl::{Airframe, SurfaceVec, Vec3};
use mavftc_core::allocate::SurfaceBounds;
use mavftc_core::build::{self, DiagnoserKind, EstimatorKind};
use mavftc_core::control::ftc::FtcVariant;

const ONSET_S: f64 = 3.0;
const DT_S: f64 = 1e-3;
const BIAS_RAD_S: f64 = 0.1;

/// What one flight gave: alarm times (s), the diagnosis 2 s after the onset, and the first
/// time (s after onset) from which every diagnosis blames `Gyro(axis)` to the end.
struct Outcome {
    alarms_s: Vec<f64>,
    at_2s: Diagnosis,
    isolated_after_s: Option<f64>,
    last: Diagnosis,
}

/// Fly 6 s with a gyro bias of `bias` (rad/s) on `axis` from [`ONSET_S`].
fn fly(axis: usize, bias: f64, dp: &DiagnosisParams, seed: u64) -> Outcome {
    let af = Airframe::cao2019();
    let cfg = Config::default();
    let model = ControlModel::from_airframe(&af);
    let mut sim = Simulator::new(
        &af,
        &SimConfig {
            actuators: ActuatorModel::Real,
            disturbance: Some(DisturbanceConfig {
                sigma_rad_s2: 0.1,
                ..DisturbanceConfig::default()
            }),
            gyro_noise_std_rad_s: 0.002,
            seed,
            ..SimConfig::default()
        },
    );
    sim.inject(FaultSpec {
        fault: Fault::Gyro {
            axis,
            fault: GyroFault::Bias { bias_rad_s: bias },
        },
        onset_s: ONSET_S,
        profile: Profile::Step,
    })
    .expect("fault accepted");
    let (e0, _, _) = reference_euler(0.0);
    sim.reset(reference(0.0).rates_rad_s, e0);
    let limits = *sim.limits_rad();
    let limit_list: Vec<f64> = (0..af.n_surfaces()).map(|j| limits[j]).collect();
    let rate_limits = sim.actuators().rate_limits_rad_s();
    let mut obs = build::estimator(
        EstimatorKind::Rbf,
        model,
        &cfg.observer,
        &Default::default(),
    )
    .expect("observer");
    let mut diag = build::diagnoser(
        DiagnoserKind::Seed000,
        model,
        &limit_list,
        dp,
        &cfg.observer,
    )
    .expect("diagnoser");
    let mut ctrl = build::controller(model, cfg.ftc, FtcVariant::Robust);
    let mut alloc = build::allocator(cfg.ftc.allocator);
    let mut servo = ActuatorBank::new(&af, ActuatorModel::Real);
    let (mut u_prev, mut pos_prev, mut unattained) =
        (SurfaceVec::zeros(), SurfaceVec::zeros(), Vec3::zeros());
    // The autopilot's attitude: the measured gyro integrated from the true start.
    let mut ahrs = sim.state().attitude;
    let steps = (6.0 / DT_S).round() as usize;
    let mut out = Outcome {
        alarms_s: Vec::new(),
        at_2s: Diagnosis::default(),
        isolated_after_s: None,
        last: Diagnosis::default(),
    };
    let mut was = false;
    for k in 0..=steps {
        let t = k as f64 * DT_S;
        let dt = if k == 0 { 0.0 } else { DT_S };
        let y = sim.state().gyro_rad_s;
        let est = obs.step(
            &Sample {
                t_s: t,
                gyro_rad_s: y,
                surfaces_rad: pos_prev,
            },
            dt,
        );
        let terms = ctrl.step(&reference(t), &y, &est, dt, &unattained);
        let bounds = SurfaceBounds::from_limits(&limits, &rate_limits, &u_prev, DT_S);
        let a = alloc.allocate(&terms.virtual_rad_s2, model.b(), &bounds);
        let d = diag.step(
            &DiagnosisInput {
                t_s: t,
                estimate: &est,
                gyro_rad_s: y,
                surfaces_rad: pos_prev,
                attitude_rad: Some(euler_from_quat(&ahrs)),
            },
            dt,
        );
        if d.detected && !was {
            out.alarms_s.push(t);
        }
        was = d.detected;
        let right = d.detected && d.element == Some(Element::Gyro(axis));
        if t >= ONSET_S {
            match (right, out.isolated_after_s) {
                (true, None) => out.isolated_after_s = Some(t - ONSET_S),
                (false, Some(_)) => out.isolated_after_s = None,
                _ => {}
            }
        }
        if (t - (ONSET_S + 2.0)).abs() < 0.5 * DT_S {
            out.at_2s = d;
        }
        out.last = d;
        if k < steps {
            sim.step(&a.u_rad, DT_S);
            ahrs = propagate(&ahrs, &y, DT_S);
        }
        u_prev = a.u_rad;
        pos_prev = servo.step(&a.u_rad, DT_S);
        unattained = a.unattained_rad_s2;
    }
    out
}

/// The target of issue 11 item 6: met since the rate-step test (`diagnose::gyro_step`); before
/// it, p was detected after 24 ms but blamed on a stuck right aileron at +2 s, and q and r were
/// detected after 20 ms, then the detection cleared before +2 s as the FTC's compensation moved
/// the signature into B u's uncertainty set.
#[test]
fn a_gyro_bias_under_an_integrating_attitude_is_isolated_from_the_residual() {
    let names = ["p", "q", "r"];
    for axis in 0..3 {
        let o = fly(axis, BIAS_RAD_S, &DiagnosisParams::default(), 7);
        let d = o.at_2s;
        eprintln!(
            "gyro bias {BIAS_RAD_S} rad/s on {}: alarms {:?} s, isolated {:?} s after onset, \
             at +2 s {:?} {:?} b̂ {:.4} rad/s, at the end {:?} b̂ {:.4}",
            names[axis],
            o.alarms_s,
            o.isolated_after_s,
            d.element,
            d.class,
            d.magnitude,
            o.last.element,
            o.last.magnitude,
        );
        assert!(
            o.alarms_s.iter().all(|&t| t >= ONSET_S),
            "{}: false alarm before onset {:?}",
            names[axis],
            o.alarms_s
        );
        assert!(d.detected, "{}: not detected at +2 s", names[axis]);
        assert_eq!(d.element, Some(Element::Gyro(axis)), "{}", names[axis]);
        assert_eq!(d.class, Some(FaultClass::GyroBias), "{}", names[axis]);
        assert!(
            (d.magnitude - BIAS_RAD_S).abs() <= 0.5 * BIAS_RAD_S,
            "{}: b̂ {}",
            names[axis],
            d.magnitude
        );
        assert!(
            o.isolated_after_s.is_some_and(|s| s <= 2.0),
            "{}",
            names[axis]
        );
    }
}

/// Without either gyro test (the isolator's gyro hypotheses, the rate-step test) the same
/// flights are blamed elsewhere (printed, the contrast).
#[test]
fn without_the_gyro_tests_the_bias_is_misattributed() {
    let p = DiagnosisParams {
        isolation_gyro: false,
        gyro_step: false,
        ..DiagnosisParams::default()
    };
    for axis in 0..3 {
        let o = fly(axis, BIAS_RAD_S, &p, 7);
        eprintln!(
            "isolation_gyro and gyro_step off, bias on axis {axis}: alarms {:?}, at +2 s {:?} {:?}",
            o.alarms_s, o.at_2s.element, o.at_2s.class
        );
        assert_ne!(o.at_2s.element, Some(Element::Gyro(axis)));
    }
}

/// The rate-step test alone (the isolator's gyro hypotheses off) names the biased axis of the
/// same flights by +2 s, with b̂ within 20 %.
#[test]
fn the_rate_step_test_alone_finds_the_bias() {
    let p = DiagnosisParams {
        isolation_gyro: false,
        ..DiagnosisParams::default()
    };
    for axis in 0..3 {
        let o = fly(axis, BIAS_RAD_S, &p, 7);
        let d = o.at_2s;
        eprintln!(
            "isolation_gyro off, gyro_step on, bias on axis {axis}: alarms {:?}, at +2 s {:?} {:.3}",
            o.alarms_s, d.element, d.magnitude
        );
        assert_eq!(d.element, Some(Element::Gyro(axis)), "axis {axis}: {d:?}");
        assert!(
            (d.magnitude - BIAS_RAD_S).abs() <= 0.2 * BIAS_RAD_S,
            "axis {axis}: {d:?}"
        );
    }
}
