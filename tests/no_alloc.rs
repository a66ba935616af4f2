//! The per-step hot path (observer + FTC + allocation, the seed-000 diagnoser, and the
//! simulator) does not allocate, before and after a fault is detected, isolated and
//! classified; nor does scheduling the model, the observers and the diagnoser at a flight
//! condition.

use mavftc::allocate::pinv::Redistributed;
use mavftc::allocate::{Allocator, SurfaceBounds};
use mavftc::config::Config;
use mavftc::control::ftc::{FtcController, FtcVariant};
use mavftc::control::Controller;
use mavftc::diagnose::{Diagnoser, DiagnosisInput, DiagnosisParams, Seed000Diagnoser};
use mavftc::estimate::highgain::{HighGainObserver, HighGainParams};
use mavftc::estimate::rbf::RbfObserver;
use mavftc::estimate::{FaultEstimator, Sample};
use mavftc::model::{ControlModel, FlightCondition};
use mavftc::reproduce::cao2019::reference;
use mavftc::sitl::disturbance::DisturbanceConfig;
use mavftc::sitl::fault::{Fault, FaultSpec, SurfaceFault};
use mavftc::sitl::profile::Profile;
use mavftc::sitl::sim::{SimConfig, Simulator};
use mavftc::sitl::{Airframe, SurfaceVec, Vec3};
use std::alloc::{GlobalAlloc, Layout, System};

struct Counting;

thread_local! {
    /// Only allocations made by the thread running the steps are counted: the test harness's
    /// own threads allocate at times of their own (seen with RUST_BACKTRACE=1).
    static COUNTED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    /// Allocations counted on this thread (so that tests running in parallel do not see
    /// each other's).
    static ALLOCS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

fn allocs() -> usize {
    ALLOCS.with(|n| n.get())
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if COUNTED.with(|c| c.get()) {
            ALLOCS.with(|n| n.set(n.get() + 1));
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn delayed_actuator_step_does_not_allocate() {
    COUNTED.with(|c| c.set(true));
    let mut af = Airframe::cao2019();
    for s in &mut af.surfaces {
        s.delay_s = 0.04;
    }
    let mut bank = mavftc::actuator::ActuatorBank::new(&af, mavftc::actuator::ActuatorModel::Real);
    let before = allocs();
    for k in 0..5000 {
        let cmd = SurfaceVec::from_element((k as f64 * 0.01).sin() * 0.2);
        bank.step(&cmd, 1e-3);
        if k == 2500 {
            bank.set_positions(&SurfaceVec::zeros());
        }
    }
    assert_eq!(allocs() - before, 0, "the delayed bank's step allocated");
}

/// Fault onset (s) of the hot-path test: after the diagnoser's default arming (2 s), so the
/// counted steps cover the armed nominal path, the detection, the isolation window and the
/// settled verdict.
const ONSET_S: f64 = 3.0;

#[test]
fn step_does_not_allocate() {
    COUNTED.with(|c| c.set(true));
    let af = Airframe::cao2019();
    let cfg = Config::default();
    let model = ControlModel::from_airframe(&af);
    let mut obs = RbfObserver::new(model, &cfg.observer);
    let mut ctrl = FtcController::new(model, cfg.ftc, FtcVariant::Robust);
    let mut alloc = Redistributed;
    // The honest plant's every stage runs in the counted steps: the estimated attitude (on by
    // default), Dryden turbulence, and a perturbed airframe with backlash.
    let sim_cfg = SimConfig {
        disturbance: Some(DisturbanceConfig::default()),
        gyro_noise_std_rad_s: 0.001,
        seed: 3,
        turbulence: Some(mavftc::sitl::turbulence::DrydenConfig::default()),
        turbulence_modulation: 0.5,
        ..Default::default()
    };
    let mut sim = Simulator::perturbed(&af, &sim_cfg, 0.1, 3).expect("a valid draw");
    // A rudder hard-over: the largest, surest signature, so the detected path runs.
    sim.inject(FaultSpec {
        fault: Fault::Surface {
            index: 4,
            fault: SurfaceFault::HardOver { positive: true },
        },
        onset_s: ONSET_S,
        profile: Profile::Step,
    })
    .expect("a valid fault");
    let lim = *sim.limits_rad();
    let mut diag = Seed000Diagnoser::new(
        model,
        lim.as_slice(),
        &DiagnosisParams::default(),
        &cfg.observer,
    )
    .expect("defaults");
    let bounds = SurfaceBounds {
        lo_rad: -lim,
        hi_rad: lim,
    };
    let mut u = SurfaceVec::zeros();
    let mut un = Vec3::zeros();
    let mut detected_steps = 0usize;
    let dt = 1e-3;
    let mut step = |k: usize| {
        let t = k as f64 * dt;
        let st = *sim.state();
        let y = st.gyro_rad_s;
        let est = obs.step(
            &Sample {
                t_s: t,
                gyro_rad_s: y,
                surfaces_rad: u,
            },
            dt,
        );
        let d = diag.step(
            &DiagnosisInput {
                t_s: t,
                estimate: &est,
                gyro_rad_s: y,
                surfaces_rad: u,
                attitude_rad: Some(st.euler_rad()),
            },
            dt,
        );
        detected_steps += usize::from(d.detected && d.element.is_some());
        let r = ctrl.step(&reference(t), &y, &est, dt, &un);
        let a = alloc.allocate(&r.virtual_rad_s2, model.b(), &bounds);
        u = a.u_rad;
        un = a.unattained_rad_s2;
        sim.step(&u, dt);
    };
    for k in 0..10 {
        step(k);
    }
    let before = allocs();
    assert!(
        before > 0,
        "the counter must see the set-up's allocations on this thread"
    );
    for k in 10..5000 {
        step(k);
    }
    let allocated = allocs() - before;
    assert!(
        detected_steps > 0,
        "the hard-over was never detected and isolated: the detected path was not exercised"
    );
    assert_eq!(allocated, 0, "the step allocated");
}

#[test]
fn scheduling_does_not_allocate() {
    COUNTED.with(|c| c.set(true));
    let af = Airframe::cao2019()
        .to_normalised()
        .expect("dimensional airframe");
    let cfg = Config::default();
    let model = ControlModel::from_airframe(&af);
    let mut rbf = RbfObserver::new(model, &cfg.observer);
    let mut hg = HighGainObserver::new(model, &HighGainParams::default()).expect("defaults");
    let limits = [0.4; 5];
    // With the self-calibration (and its control columns) on: its filter is in the hot path.
    let learning = DiagnosisParams {
        self_calibration: true,
        selfcal_control: true,
        ..Default::default()
    };
    let mut diag = Seed000Diagnoser::new(model, &limits, &learning, &cfg.observer).expect("valid");
    // Calibrating: it learns whatever this synthetic flight's excursions (its f̂ is not a
    // nominal flight's), so the learning path runs.
    diag.set_calibrating(true);
    let dt = 25e-3;
    let mut step = |k: usize| {
        let t = k as f64 * dt;
        let c = FlightCondition {
            airspeed_m_s: 20.0 + 5.0 * (0.3 * t).sin(),
            density_kg_m3: 1.2,
            specific_force_m_s2: (k % 2 == 0).then(|| Vec3::new(0.1, 0.2, -9.8)),
            // Every fourth sample without an accelerometer but with an attitude.
            steady_attitude_rad: (k % 4 == 1).then(|| Vec3::new(0.3, 0.05, 1.0)),
        };
        let m = model.scheduled(&c);
        rbf.set_condition(&c);
        hg.set_condition(&c);
        diag.set_condition(&c);
        let s = Sample {
            t_s: t,
            gyro_rad_s: Vec3::new(0.1 * t.sin(), 0.0, 0.05),
            surfaces_rad: SurfaceVec::from_fn(|j, _| 0.01 * j as f64),
        };
        let est = rbf.step(&s, dt);
        hg.step(&s, dt);
        let d = diag.step(
            &DiagnosisInput {
                t_s: t,
                estimate: &est,
                gyro_rad_s: s.gyro_rad_s,
                surfaces_rad: s.surfaces_rad,
                attitude_rad: None,
            },
            dt,
        );
        assert!(m.q().iter().all(|v| v.is_finite()) && d.residual_norm.is_finite());
    };
    for k in 0..10 {
        step(k);
    }
    let before = allocs();
    assert!(before > 0, "the counter must see the set-up's allocations");
    for k in 10..2000 {
        step(k);
    }
    assert_eq!(allocs() - before, 0, "scheduling allocated");
    let learnt = diag.self_calibration().map_or(0, |c| c.updates());
    assert!(
        learnt > 0,
        "the self-calibration never updated: its path was not exercised"
    );
}
