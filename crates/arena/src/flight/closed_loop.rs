//! The state of one arena flight and its step: the simulator, the parts built by
//! `mavftc_core::build`, the companion-side servo model, and the running metrics.
//!
//! Inputs: the airframe, parameters, [`FlightSpec`] and [`LoopKind`] (at build), then the step
//! index k (the loop runs k = 0..=steps, t = k·dt_s in s). Output: the [`FlightResult`] at
//! [`ClosedLoop::finish`], and one [`TraceRow`] per step when tracing. Body FRD, SI units.
//!
//! Per physics step: the telemetry path ([`SensorPath`]) records the measured gyro and the
//! autopilot's attitude estimate; on a companion sample (every `1/(telemetry_hz·dt)` steps)
//! the delayed measurements go gyro → estimator (on the servo-model positions of the last
//! commands) → controller → allocator (bounds: position ∩ rate-reachable from the last command
//! over one companion interval) → diagnoser, and the commands are held until the next sample;
//! then metrics → the simulator integrates one step (not after the last sample).
//! The diagnoser's attitude is the simulator's estimate (`SimState::attitude_est`, a Mahony
//! filter on the measured gyro, accelerometer and compass); the truth serves the metrics only.
//! Metrics count samples with t ≥ the onset (the whole flight when nominal).

use super::sensor_path::SensorPath;
use super::TraceRow;
use super::{Airframes, FlightError, FlightResult, FlightSpec, LoopKind, Manoeuvre};
use mavftc_core::allocate::{Allocation, Allocator, SurfaceBounds};
use mavftc_core::build;
use mavftc_core::control::Controller;
use mavftc_core::diagnose::{Diagnoser, Diagnosis, DiagnosisInput, DiagnosisParams};
use mavftc_core::estimate::highgain::HighGainParams;
use mavftc_core::estimate::{Estimate, FaultEstimator, Sample};
use mavftc_core::model::ControlModel;
use mavftc_link::config::Config;
use mavftc_sitl::actuator::{ActuatorBank, ActuatorModel};
use mavftc_sitl::disturbance::DisturbanceConfig;
use mavftc_sitl::fault::{Fault, FaultSpec};
use mavftc_sitl::kinematics::wrap_pi;
use mavftc_sitl::sim::{SimConfig, Simulator};
use mavftc_sitl::turbulence::DrydenConfig;
use mavftc_sitl::{Airframe, SurfaceVec, Vec3};

/// The loop's parts, as the factory builds them for a [`LoopKind`].
struct Parts {
    obs: Option<Box<dyn FaultEstimator>>,
    diag: Box<dyn Diagnoser>,
    ctrl: Box<dyn Controller>,
    alloc: Box<dyn Allocator>,
}

impl Parts {
    fn build(
        cfg: &Config,
        dp: &DiagnosisParams,
        hg: &HighGainParams,
        model: ControlModel,
        limit_list: &[f64],
        kind: LoopKind,
    ) -> Result<Self, FlightError> {
        let err = |source| FlightError::Build { kind, source };
        let obs = match kind.estimator() {
            Some(k) => Some(build::estimator(k, model, &cfg.observer, hg).map_err(err)?),
            None => None,
        };
        let diag = build::diagnoser(kind.diagnoser(), model, limit_list, dp, &cfg.observer)
            .map_err(err)?;
        Ok(Self {
            obs,
            diag,
            ctrl: build::controller(model, cfg.ftc, kind.variant()),
            alloc: build::allocator(cfg.ftc.allocator),
        })
    }
}

/// Sums behind the RMS figures, over the metric span.
#[derive(Default)]
struct Sums {
    fault_se: f64,
    track_se: f64,
    samples: usize,
}

/// One flight in progress.
pub(super) struct ClosedLoop {
    sim: Simulator,
    model: ControlModel,
    parts: Parts,
    limits: SurfaceVec,
    rates: SurfaceVec,
    dt_s: f64,
    attitude_input: bool,
    manoeuvre: Manoeuvre,
    onset: Option<f64>,
    actuator_fault: bool,
    /// The servo model the companion holds (the airframe's lag and limits): the estimator and
    /// the diagnoser get the positions it predicts for the commands, not the raw commands.
    servo: ActuatorBank,
    u_prev: SurfaceVec,
    pos_prev: SurfaceVec,
    unattained: Vec3,
    /// The diagnoser calibrates until this time (s); no alarm is recorded before it.
    calibration_s: f64,
    calibrating: bool,
    /// Telemetry rate and latency: when the companion runs and what it sees.
    path: SensorPath,
    /// The companion's last outputs, held between its samples.
    held: (Estimate, Allocation, Diagnosis),
    was_detected: bool,
    res: FlightResult,
    sums: Sums,
}

fn simulator(af: &Airframe, spec: &FlightSpec) -> Result<Simulator, FlightError> {
    let sim_cfg = SimConfig {
        actuators: ActuatorModel::Real,
        disturbance: Some(DisturbanceConfig {
            sigma_rad_s2: spec.sigma_rad_s2,
            ..DisturbanceConfig::default()
        }),
        gyro_noise_std_rad_s: spec.gyro_noise_rad_s,
        seed: spec.seed,
        turbulence: (spec.turbulence_w20_m_s > 0.0)
            .then(|| DrydenConfig::for_airframe(af, spec.turbulence_w20_m_s)),
        turbulence_modulation: spec.turbulence_modulation,
        // The diagnoser sees the attitude estimated from the measured sensors.
        ..SimConfig::default()
    };
    let mut sim = Simulator::perturbed(af, &sim_cfg, spec.plant_perturbation, spec.seed)?;
    if spec.servo_deadband_rad > 0.0 {
        sim.set_deadband(&mavftc_sitl::SurfaceVec::from_element(
            spec.servo_deadband_rad,
        ));
    }
    if let Some(f) = spec.fault {
        sim.inject(f)?;
    }
    let (e0, _, _) = spec.manoeuvre.euler(0.0);
    sim.reset(spec.manoeuvre.reference(0.0).rates_rad_s, e0);
    Ok(sim)
}

impl ClosedLoop {
    pub(super) fn new(
        afs: Airframes<'_>,
        cfg: &Config,
        dp: &DiagnosisParams,
        hg: &HighGainParams,
        spec: &FlightSpec,
        kind: LoopKind,
    ) -> Result<Self, FlightError> {
        let af = afs.model;
        let model = ControlModel::with_mismatch(af, &spec.mismatch);
        let sim = simulator(afs.plant, spec)?;
        // The companion knows the nominal servos, not the (perturbed) plant's.
        let servo = ActuatorBank::new(af, ActuatorModel::Real);
        let limits = servo.limits_rad();
        let limit_list: Vec<f64> = (0..af.n_surfaces()).map(|j| limits[j]).collect();
        let rates = servo.rate_limits_rad_s();
        // The companion's adaptive floor (`companion.floor = adaptive`, see
        // `mavftc_link::companion::diagnoser`): the same parameters.
        let dp = if spec.adaptive_floor {
            mavftc_link::companion::diagnoser::adaptive(&Config {
                diagnosis: *dp,
                ..cfg.clone()
            })
        } else {
            *dp
        };
        let mut parts = Parts::build(cfg, &dp, hg, model, &limit_list, kind)?;
        let calibrating = spec.calibration_s > 0.0;
        parts.diag.set_calibrating(calibrating);
        let path = SensorPath::new(spec.dt_s, spec.telemetry_hz, spec.sensor_latency_s)?;
        Ok(Self {
            sim,
            model,
            parts,
            limits,
            rates,
            dt_s: spec.dt_s,
            attitude_input: spec.attitude_input,
            manoeuvre: spec.manoeuvre,
            onset: spec.fault.map(|f| f.onset_s),
            actuator_fault: matches!(
                spec.fault,
                Some(FaultSpec {
                    fault: Fault::Surface { .. } | Fault::Additive { .. },
                    ..
                })
            ),
            servo,
            u_prev: SurfaceVec::zeros(),
            pos_prev: SurfaceVec::zeros(),
            unattained: Vec3::zeros(),
            calibration_s: spec.calibration_s,
            calibrating,
            path,
            held: (
                Estimate::default(),
                Allocation {
                    u_rad: SurfaceVec::zeros(),
                    achieved_rad_s2: Vec3::zeros(),
                    unattained_rad_s2: Vec3::zeros(),
                    saturated: false,
                },
                Diagnosis::default(),
            ),
            was_detected: false,
            res: FlightResult {
                alarms_s: Vec::new(),
                last_detected: None,
                first_after_onset: None,
                fault_rmse: f64::NAN,
                track_rmse: 0.0,
                peak_attitude_err: 0.0,
                steps: 0,
                wall_ns: 0,
            },
            sums: Sums::default(),
        })
    }

    /// Estimate, control, allocate and diagnose at a companion sample (time t, interval dt)
    /// on the delayed measurements `y` (gyro) and `euler` (the autopilot's estimate).
    fn act(&mut self, t: f64, dt: f64, y: Vec3, euler: Vec3) -> (Estimate, Allocation, Diagnosis) {
        let p = &mut self.parts;
        let est = match p.obs.as_mut() {
            Some(o) => o.step(
                &Sample {
                    t_s: t,
                    gyro_rad_s: y,
                    surfaces_rad: self.pos_prev,
                },
                dt,
            ),
            None => Estimate::default(),
        };
        let r = self.manoeuvre.reference(t);
        let terms = p.ctrl.step(&r, &y, &est, dt, &self.unattained);
        let dt_c = self.dt_s * self.path.every() as f64;
        let bounds = SurfaceBounds::from_limits(&self.limits, &self.rates, &self.u_prev, dt_c);
        let a = p
            .alloc
            .allocate(&terms.virtual_rad_s2, self.model.b(), &bounds);
        let d = p.diag.step(
            &DiagnosisInput {
                t_s: t,
                estimate: &est,
                gyro_rad_s: y,
                surfaces_rad: self.pos_prev,
                // The estimate (from the measured, possibly faulty gyro), never the truth.
                attitude_rad: self.attitude_input.then_some(euler),
            },
            dt,
        );
        self.u_prev = a.u_rad;
        self.pos_prev = self.servo.step(&a.u_rad, dt_c);
        self.unattained = a.unattained_rad_s2;
        (est, a, d)
    }

    /// Alarms: a rising edge of `detected` is an alarm; the settled verdict is the last
    /// diagnosis with `detected`.
    fn record_alarm(&mut self, t: f64, d: Diagnosis) {
        if d.detected {
            if !self.was_detected {
                self.res.alarms_s.push(t);
                if self.res.first_after_onset.is_none() && self.onset.is_some_and(|o| t >= o) {
                    self.res.first_after_onset = Some(d);
                }
            }
            self.res.last_detected = Some(d);
        }
        self.was_detected = d.detected;
    }

    /// One sample k of `steps`; `trace` receives its row when given.
    pub(super) fn step(&mut self, k: usize, steps: usize, trace: Option<&mut Vec<TraceRow>>) {
        let t = k as f64 * self.dt_s;
        let st = *self.sim.state();
        // The surface positions the estimator is given over this companion interval.
        let pos_seen = self.pos_prev;
        if let Some((y, euler_est)) = self.path.push(k, &st.gyro_rad_s, &st.euler_est_rad()) {
            let dt = if k == 0 {
                0.0
            } else {
                self.dt_s * self.path.every() as f64
            };
            if self.calibrating && t >= self.calibration_s {
                self.calibrating = false;
                self.parts.diag.set_calibrating(false);
            }
            self.held = self.act(t, dt, y, euler_est);
            if !self.calibrating {
                self.record_alarm(t, self.held.2);
            }
        }
        let (est, a, d) = self.held;
        let r = self.manoeuvre.reference(t);
        let euler = st.euler_rad();
        let (er, _, _) = self.manoeuvre.euler(t);
        let att_err = Vec3::new(
            wrap_pi(euler[0] - er[0]),
            wrap_pi(euler[1] - er[1]),
            wrap_pi(euler[2] - er[2]),
        );
        // True plant minus model (no disturbance): the lumped term a perfect observer would
        // give; computed only when the fault RMSE or a trace uses it.
        let lumped_true = if self.actuator_fault || trace.is_some() {
            self.sim.plant().rates_dot(
                &st.rates_rad_s,
                &st.effective_rad,
                &st.additive_fault_rad_s2,
            ) - self.model.rhs(&st.rates_rad_s, &pos_seen)
        } else {
            Vec3::zeros()
        };
        let f_true = if k > 0 && self.actuator_fault {
            lumped_true
        } else {
            Vec3::zeros()
        };
        if t >= self.onset.unwrap_or(0.0) {
            if self.actuator_fault {
                self.sums.fault_se += (est.fault_rad_s2 - f_true).norm_squared();
            }
            self.sums.track_se += (st.rates_rad_s - r.rates_rad_s).norm_squared();
            self.res.peak_attitude_err = self.res.peak_attitude_err.max(att_err.amax());
            self.sums.samples += 1;
        }
        if let Some(tr) = trace {
            tr.push(TraceRow {
                t_s: t,
                f_true,
                lumped_true,
                rates: st.rates_rad_s,
                surfaces: pos_seen,
                f_hat: est.fault_rad_s2,
                residual: d.residual_norm,
                threshold: d.threshold,
                detected: d.detected,
                euler_err: att_err,
            });
        }
        if k < steps {
            self.sim.step(&a.u_rad, self.dt_s);
        }
    }

    /// The flight's summary after `steps` steps and `wall_ns` of loop time.
    pub(super) fn finish(self, steps: usize, wall_ns: u128) -> FlightResult {
        let mut res = self.res;
        res.steps = steps;
        res.wall_ns = wall_ns;
        let n = self.sums.samples.max(1) as f64;
        if self.actuator_fault {
            res.fault_rmse = (self.sums.fault_se / n).sqrt();
        }
        res.track_rmse = (self.sums.track_se / n).sqrt();
        res
    }
}
