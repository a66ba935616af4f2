//! One closed-loop flight of the arena: simulator (real actuators, disturbance, gyro noise,
//! optional fault) → estimator → controller → allocator, with a diagnoser watching.
//!
//! Inputs: a [`FlightSpec`] (step dt_s in s, duration in s, seed, disturbance bound σ in rad/s²,
//! gyro noise in rad/s, model mismatch, fault) and a [`LoopKind`]. Output: a [`FlightResult`]
//! (alarm times in s, the diagnosis in force at the end, fault-estimate and tracking errors,
//! steps and wall time), or a [`FlightError`] when the loop cannot be built from its
//! parameters or the fault is refused (never a silent fallback). Body FRD, SI units.
//!
//! The parts come from the one factory, `mavftc_core::build`, so a method is the same code as
//! in the companion: [`LoopKind`] names the estimator kind, the diagnoser kind and the FTC
//! variant; the allocator is the parameter file's `ftc.allocator`.
//!
//! The estimator and the diagnoser are given the surface positions predicted by the servo
//! model (the airframe's first-order lag, rate and position limits, run on the commands), not
//! the raw commands: fed the raw commands, the observer reads the servo lag as a fault and,
//! through the FTC's −f̂ compensation, closes an oscillating loop that hides small faults.
//!
//! The estimator, the controller and the allocator all use the *model*
//! `ControlModel::with_mismatch(af, mm)`; the simulator flies the airframe itself, or, with a
//! plant perturbation, the airframe perturbed derivative by derivative
//! (`mavftc_sitl::perturb`, with its servo changes and backlash). The diagnoser sees what an
//! autopilot would give it: the gyro, the commanded deflections of the last interval and the
//! attitude estimated by the simulated autopilot (Euler ZYX). The reference is the spec's
//! [`Manoeuvre`]; the vehicle starts on it.

mod closed_loop;
mod reference;
pub mod sensor_path;

pub use reference::{reference, reference_euler, Manoeuvre};

use closed_loop::ClosedLoop;
use mavftc_core::build::{BuildError, DiagnoserKind, EstimatorKind};
use mavftc_core::control::ftc::FtcVariant;
use mavftc_core::diagnose::{Diagnosis, DiagnosisParams};
use mavftc_core::estimate::highgain::HighGainParams;
use mavftc_core::model::Mismatch;
use mavftc_link::config::Config;
use mavftc_sitl::fault::{FaultError, FaultSpec};
use mavftc_sitl::{Airframe, SurfaceVec, Vec3};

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

impl LoopKind {
    /// The fault estimator that flies (none for the contrast loop).
    pub fn estimator(self) -> Option<EstimatorKind> {
        match self {
            LoopKind::Rbf => Some(EstimatorKind::Rbf),
            LoopKind::HighGain => Some(EstimatorKind::Highgain),
            LoopKind::Contrast => None,
        }
    }

    /// The diagnoser that watches.
    pub fn diagnoser(self) -> DiagnoserKind {
        match self {
            LoopKind::Rbf | LoopKind::HighGain => DiagnoserKind::Seed000,
            LoopKind::Contrast => DiagnoserKind::Px4Rule,
        }
    }

    /// The FTC law.
    pub fn variant(self) -> FtcVariant {
        match self {
            LoopKind::Contrast => FtcVariant::Contrast,
            LoopKind::Rbf | LoopKind::HighGain => FtcVariant::Robust,
        }
    }
}

/// Why a flight could not be flown.
#[derive(Debug, thiserror::Error)]
pub enum FlightError {
    #[error("building the {kind:?} loop: {source}")]
    Build {
        kind: LoopKind,
        #[source]
        source: BuildError,
    },
    #[error("the simulator refused the fault: {0}")]
    Fault(#[from] FaultError),
    #[error("the telemetry path: {0}")]
    SensorPath(#[from] sensor_path::SensorPathError),
    #[error("the perturbed plant is not a valid airframe: {0}")]
    Plant(#[from] mavftc_sitl::AirframeError),
}

/// One flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightSpec {
    pub dt_s: f64,
    pub duration_s: f64,
    pub seed: u64,
    pub sigma_rad_s2: f64,
    pub gyro_noise_rad_s: f64,
    /// The model's scalar mismatch (applied to the observer's model).
    pub mismatch: Mismatch,
    /// Level of the plant's independent perturbation (`mavftc_sitl::perturb`; 0 = the plant
    /// is the airframe).
    pub plant_perturbation: f64,
    pub manoeuvre: Manoeuvre,
    pub fault: Option<FaultSpec>,
    /// Whether the diagnoser gets the (estimated) attitude.
    pub attitude_input: bool,
    /// Rate at which the companion receives telemetry and runs (Hz; ≤ 1/dt_s).
    pub telemetry_hz: f64,
    /// Age of the telemetry when the companion receives it (s).
    pub sensor_latency_s: f64,
    /// Dryden turbulence: wind at 6 m, W20 (m/s; 0 = none), at 50 m above ground.
    pub turbulence_w20_m_s: f64,
    /// Depth of the turbulence intensity's slow variation (0 = stationary).
    pub turbulence_modulation: f64,
    /// Every plant servo's command deadband, full width (rad; 0 = none).
    pub servo_deadband_rad: f64,
    /// The companion's adaptive floor (`diagnosis.noise_adapt` and the servo-lag allowance).
    pub adaptive_floor: bool,
    /// The diagnoser calibrates (output discarded, no alarm recorded) until this time (s).
    pub calibration_s: f64,
}

impl FlightSpec {
    /// A flight of `duration_s` at `dt_s` with no disturbance, noise, mismatch or fault, on
    /// the dev manoeuvre, with the attitude given to the diagnoser.
    pub fn plain(dt_s: f64, duration_s: f64, seed: u64) -> Self {
        Self {
            dt_s,
            duration_s,
            seed,
            sigma_rad_s2: 0.0,
            gyro_noise_rad_s: 0.0,
            mismatch: Mismatch::default(),
            plant_perturbation: 0.0,
            manoeuvre: Manoeuvre::Sines,
            fault: None,
            attitude_input: true,
            telemetry_hz: 1.0 / dt_s,
            sensor_latency_s: 0.0,
            turbulence_w20_m_s: 0.0,
            turbulence_modulation: 0.0,
            servo_deadband_rad: 0.0,
            adaptive_floor: false,
            calibration_s: 0.0,
        }
    }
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

/// The airframe the companion's model is built from and the one the simulator flies (the
/// same unless a suite's `plant_airframe` gives another; a plant perturbation applies on top).
#[derive(Debug, Clone, Copy)]
pub struct Airframes<'a> {
    pub model: &'a Airframe,
    pub plant: &'a Airframe,
}

impl<'a> From<&'a Airframe> for Airframes<'a> {
    fn from(af: &'a Airframe) -> Self {
        Self {
            model: af,
            plant: af,
        }
    }
}

/// Build the parts and fly. `trace` receives every step when given.
pub fn fly<'a>(
    af: impl Into<Airframes<'a>>,
    cfg: &Config,
    dp: &DiagnosisParams,
    hg: &HighGainParams,
    spec: &FlightSpec,
    kind: LoopKind,
    mut trace: Option<&mut Vec<TraceRow>>,
) -> Result<FlightResult, FlightError> {
    let mut lp = ClosedLoop::new(af.into(), cfg, dp, hg, spec, kind)?;
    let steps = (spec.duration_s / spec.dt_s).round() as usize;
    let t0 = std::time::Instant::now();
    for k in 0..=steps {
        lp.step(k, steps, trace.as_deref_mut());
    }
    let wall_ns = t0.elapsed().as_nanos();
    Ok(lp.finish(steps, wall_ns))
}
