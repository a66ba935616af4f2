//! One closed-loop flight of the arena: simulator (real actuators, disturbance, gyro noise,
//! optional fault) → estimator → controller → allocator, with a diagnoser watching.
//!
//! Inputs: a [`FlightSpec`] (step dt_s in s, duration in s, seed, disturbance bound σ in rad/s²,
//! gyro noise in rad/s, model mismatch, fault) and a [`LoopKind`]. Output: a [`FlightResult`]
//! (alarm times in s, the diagnosis in force at the end, fault-estimate and tracking errors,
//! steps and wall time). Body FRD, SI units.
//!
//! The estimator and the diagnoser are given the surface positions predicted by the servo
//! model (the airframe's first-order lag, rate and position limits, run on the commands):
//! fed the raw commands, the observer reads the 20 ms servo lag as a fault and, through the
//! FTC's −f̂ compensation, closes a loop that oscillates at ≈ 14 Hz with ±1 rad/s² in f̂
//! (measured on the nominal flight; it hides every fault below that).
//!
//! The estimator, the controller and the allocator all use the *model*
//! `ControlModel::with_mismatch(af, mm)`; the simulator flies the airframe itself. The
//! diagnoser sees what an autopilot would give it: the gyro, the commanded deflections of the
//! last interval and the attitude (Euler ZYX).
//!
//! Reference ([`reference_euler`]): gentle attitude sinusoids on all three axes,
//! `φ_r = 0.4 sin(1.2 t)`, `θ_r = 0.1 sin(0.7 t + 0.5)`, `ψ_r = 0.2 sin(0.5 t)` (rad), so
//! that every surface is exercised (a roll-only reference leaves the rudder at 0, where a
//! floating rudder is invisible, and makes left and right ailerons indistinguishable), and
//! the elevators swing by ≈ ±0.1 rad, so that a 50 % loss of effectiveness on them moves f̂
//! above the threshold (a loss is only visible in proportion to the deflection).
//! The vehicle starts on the reference.

use mavftc_core::allocate::pinv::{Prioritised, PseudoInverse, Redistributed};
use mavftc_core::allocate::{Allocator, SurfaceBounds};
use mavftc_core::control::ftc::{FtcController, FtcVariant};
use mavftc_core::control::{Controller, Reference};
use mavftc_core::diagnose::px4_rule::Px4AttitudeRule;
use mavftc_core::diagnose::{
    Diagnoser, Diagnosis, DiagnosisInput, DiagnosisParams, Seed000Diagnoser,
};
use mavftc_core::estimate::highgain::{HighGainObserver, HighGainParams};
use mavftc_core::estimate::rbf::RbfObserver;
use mavftc_core::estimate::{Estimate, FaultEstimator, Sample};
use mavftc_core::model::{ControlModel, Mismatch};
use mavftc_link::config::{AllocatorKind, Config};
use mavftc_sitl::actuator::{ActuatorBank, ActuatorModel};
use mavftc_sitl::disturbance::DisturbanceConfig;
use mavftc_sitl::fault::{Fault, FaultSpec};
use mavftc_sitl::kinematics::{body_rates_dot_from_euler, body_rates_from_euler, wrap_pi};
use mavftc_sitl::sim::{SimConfig, Simulator};
use mavftc_sitl::{Airframe, SurfaceVec, Vec3};

/// The reference attitude (rad), its rate and acceleration.
pub fn reference_euler(t: f64) -> (Vec3, Vec3, Vec3) {
    let (a1, w1) = (0.4, 1.2);
    let (a2, w2, p2) = (0.1, 0.7, 0.5);
    let (a3, w3) = (0.2, 0.5);
    (
        Vec3::new(
            a1 * (w1 * t).sin(),
            a2 * (w2 * t + p2).sin(),
            a3 * (w3 * t).sin(),
        ),
        Vec3::new(
            a1 * w1 * (w1 * t).cos(),
            a2 * w2 * (w2 * t + p2).cos(),
            a3 * w3 * (w3 * t).cos(),
        ),
        Vec3::new(
            -a1 * w1 * w1 * (w1 * t).sin(),
            -a2 * w2 * w2 * (w2 * t + p2).sin(),
            -a3 * w3 * w3 * (w3 * t).sin(),
        ),
    )
}

/// x_r and ẋ_r of [`reference_euler`].
pub fn reference(t: f64) -> Reference {
    let (e, ed, edd) = reference_euler(t);
    Reference {
        rates_rad_s: body_rates_from_euler(&e, &ed),
        rates_dot_rad_s2: body_rates_dot_from_euler(&e, &ed, &edd),
    }
}

/// What flies and what watches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum LoopKind {
    /// RBF observer → robust FTC; Seed000Diagnoser on the RBF estimate.
    Rbf,
    /// High-gain observer → robust FTC; Seed000Diagnoser on the high-gain estimate.
    HighGain,
    /// Contrast controller (eq. 30, no fault compensation); PX4 attitude rule watching.
    Contrast,
}

/// One flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightSpec {
    pub dt_s: f64,
    pub duration_s: f64,
    pub seed: u64,
    pub sigma_rad_s2: f64,
    pub gyro_noise_rad_s: f64,
    pub mismatch: Mismatch,
    pub fault: Option<FaultSpec>,
    /// Whether the diagnoser gets the attitude.
    pub attitude_input: bool,
}

/// One logged step (only when tracing).
#[derive(Debug, Clone, Copy)]
pub struct TraceRow {
    pub t_s: f64,
    /// The lumped fault f_true (0 without an actuator fault; see `fault_rmse`).
    pub f_true: Vec3,
    /// True plant minus model at this step, whatever its cause (fault or model mismatch; no
    /// disturbance), rad/s²: what a perfect observer of the lumped term would give.
    pub lumped_true: Vec3,
    /// True body rates (rad/s).
    pub rates: Vec3,
    /// Surface positions the estimator was given (servo-model prediction, rad).
    pub surfaces: SurfaceVec,
    pub f_hat: Vec3,
    pub residual: f64,
    pub threshold: f64,
    pub detected: bool,
    pub euler_err: Vec3,
}

/// Summary of one flight.
#[derive(Debug, Clone)]
pub struct FlightResult {
    /// Times (s) at which the diagnoser's `detected` went from false to true.
    pub alarms_s: Vec<f64>,
    /// The last diagnosis with `detected` (the settled verdict), if any.
    pub last_detected: Option<Diagnosis>,
    /// The diagnosis at the first alarm at or after the onset.
    pub first_after_onset: Option<Diagnosis>,
    /// RMS of f̂ − f_true over t ≥ onset (rad/s², norm); NaN without an actuator fault.
    pub fault_rmse: f64,
    /// RMS of ‖x − x_r‖ over t ≥ onset (or the whole flight when nominal) (rad/s).
    pub track_rmse: f64,
    /// Largest |attitude error| component over the same span (rad).
    pub peak_attitude_err: f64,
    pub steps: usize,
    /// Wall time of the loop (ns), measured by the caller's clock (not part of any result
    /// that must be deterministic).
    pub wall_ns: u128,
}

/// Build the parts and fly. `trace` receives every step when given.
pub fn fly(
    af: &Airframe,
    cfg: &Config,
    dp: &DiagnosisParams,
    hg: &HighGainParams,
    spec: &FlightSpec,
    kind: LoopKind,
    mut trace: Option<&mut Vec<TraceRow>>,
) -> FlightResult {
    let model = ControlModel::with_mismatch(af, &spec.mismatch);
    let sim_cfg = SimConfig {
        actuators: ActuatorModel::Real,
        disturbance: Some(DisturbanceConfig {
            sigma_rad_s2: spec.sigma_rad_s2,
            ..DisturbanceConfig::default()
        }),
        gyro_noise_std_rad_s: spec.gyro_noise_rad_s,
        seed: spec.seed,
    };
    let mut sim = Simulator::new(af, &sim_cfg);
    let onset = spec.fault.map(|f| f.onset_s);
    let actuator_fault = matches!(
        spec.fault,
        Some(FaultSpec {
            fault: Fault::Surface { .. } | Fault::Additive { .. },
            ..
        })
    );
    if let Some(f) = spec.fault {
        // Scenarios are validated when the suite is built; a refused fault flies nominal.
        let _ = sim.inject(f);
    }
    let (e0, _, _) = reference_euler(0.0);
    sim.reset(reference(0.0).rates_rad_s, e0);
    let limits = *sim.limits_rad();
    let limit_list: Vec<f64> = (0..af.n_surfaces()).map(|j| limits[j]).collect();
    let rates = sim.actuators().rate_limits_rad_s();

    let mut obs: Option<Box<dyn FaultEstimator>> = match kind {
        LoopKind::Rbf => Some(Box::new(RbfObserver::new(model, &cfg.observer))),
        // Parameters are validated by the suite loader; fall back to defaults otherwise.
        LoopKind::HighGain => Some(Box::new(HighGainObserver::new(model, hg).unwrap_or_else(
            |_| HighGainObserver::new(model, &HighGainParams::default()).expect("defaults valid"),
        ))),
        LoopKind::Contrast => None,
    };
    let mut diag: Box<dyn Diagnoser> = match kind {
        LoopKind::Rbf | LoopKind::HighGain => {
            match Seed000Diagnoser::new(model, &limit_list, dp, &cfg.observer) {
                Ok(d) => Box::new(d),
                Err(_) => Box::new(
                    Seed000Diagnoser::new(
                        model,
                        &limit_list,
                        &DiagnosisParams::default(),
                        &cfg.observer,
                    )
                    .expect("defaults valid"),
                ),
            }
        }
        LoopKind::Contrast => Box::new(Px4AttitudeRule::new(dp)),
    };
    let variant = if kind == LoopKind::Contrast {
        FtcVariant::Contrast
    } else {
        FtcVariant::Robust
    };
    let mut ctrl = FtcController::new(model, cfg.ftc, variant);
    let mut alloc: Box<dyn Allocator> = match cfg.ftc.allocator {
        AllocatorKind::Pinv => Box::new(PseudoInverse),
        AllocatorKind::Redistributed => Box::new(Redistributed),
        AllocatorKind::Prioritised => Box::new(Prioritised),
    };

    let steps = (spec.duration_s / spec.dt_s).round() as usize;
    let metric_from = onset.unwrap_or(0.0);
    let mut res = FlightResult {
        alarms_s: Vec::new(),
        last_detected: None,
        first_after_onset: None,
        fault_rmse: f64::NAN,
        track_rmse: 0.0,
        peak_attitude_err: 0.0,
        steps,
        wall_ns: 0,
    };
    let (mut f_se, mut t_se, mut n_m) = (0.0, 0.0, 0usize);
    // The servo model the companion holds (the airframe's lag and limits): the estimator and
    // the diagnoser get the positions it predicts for the commands, not the raw commands.
    let mut servo = ActuatorBank::new(af, ActuatorModel::Real);
    let mut u_prev = SurfaceVec::zeros();
    let mut pos_prev = SurfaceVec::zeros();
    let mut unattained = Vec3::zeros();
    let mut was_detected = false;
    let t0 = std::time::Instant::now();
    for k in 0..=steps {
        let t = k as f64 * spec.dt_s;
        let st = *sim.state();
        let dt = if k == 0 { 0.0 } else { spec.dt_s };
        let y = st.gyro_rad_s;
        let est = match obs.as_mut() {
            Some(o) => o.step(
                &Sample {
                    t_s: t,
                    gyro_rad_s: y,
                    surfaces_rad: pos_prev,
                },
                dt,
            ),
            None => Estimate::default(),
        };
        let r = reference(t);
        let terms = ctrl.step(&r, &y, &est, dt, &unattained);
        let bounds = SurfaceBounds::from_limits(&limits, &rates, &u_prev, spec.dt_s);
        let a = alloc.allocate(&terms.virtual_rad_s2, model.b(), &bounds);
        let euler = st.euler_rad();
        let d = diag.step(
            &DiagnosisInput {
                t_s: t,
                estimate: &est,
                gyro_rad_s: y,
                surfaces_rad: pos_prev,
                attitude_rad: spec.attitude_input.then_some(euler),
            },
            dt,
        );
        if d.detected {
            if !was_detected {
                res.alarms_s.push(t);
                if res.first_after_onset.is_none() && onset.is_some_and(|o| t >= o) {
                    res.first_after_onset = Some(d);
                }
            }
            res.last_detected = Some(d);
        }
        was_detected = d.detected;
        let (er, _, _) = reference_euler(t);
        let att_err = Vec3::new(
            wrap_pi(euler[0] - er[0]),
            wrap_pi(euler[1] - er[1]),
            wrap_pi(euler[2] - er[2]),
        );
        // True plant minus model (no disturbance): the lumped term a perfect observer would
        // give; computed only when the fault RMSE or a trace uses it.
        let lumped_true = if actuator_fault || trace.is_some() {
            sim.plant().rates_dot(
                &st.rates_rad_s,
                &st.effective_rad,
                &st.additive_fault_rad_s2,
            ) - model.rhs(&st.rates_rad_s, &pos_prev)
        } else {
            Vec3::zeros()
        };
        let f_true = if k > 0 && actuator_fault {
            lumped_true
        } else {
            Vec3::zeros()
        };
        if t >= metric_from {
            if actuator_fault {
                f_se += (est.fault_rad_s2 - f_true).norm_squared();
            }
            t_se += (st.rates_rad_s - r.rates_rad_s).norm_squared();
            res.peak_attitude_err = res.peak_attitude_err.max(att_err.amax());
            n_m += 1;
        }
        if let Some(tr) = trace.as_deref_mut() {
            tr.push(TraceRow {
                t_s: t,
                f_true,
                lumped_true,
                rates: st.rates_rad_s,
                surfaces: pos_prev,
                f_hat: est.fault_rad_s2,
                residual: d.residual_norm,
                threshold: d.threshold,
                detected: d.detected,
                euler_err: att_err,
            });
        }
        if k < steps {
            sim.step(&a.u_rad, spec.dt_s);
        }
        u_prev = a.u_rad;
        pos_prev = servo.step(&a.u_rad, spec.dt_s);
        unattained = a.unattained_rad_s2;
    }
    res.wall_ns = t0.elapsed().as_nanos();
    let n = n_m.max(1) as f64;
    if actuator_fault {
        res.fault_rmse = (f_se / n).sqrt();
    }
    res.track_rmse = (t_se / n).sqrt();
    res
}
