//! Fault diagnosis on top of any estimator: detection (residual thresholds with debounce),
//! isolation (which surface or gyro axis), classification (what kind of fault) and
//! magnitude estimation, then the [`supervisor`] state machine.
//!
//! Input per step: a [`DiagnosisInput`] (the estimator's [`Estimate`], the measured rates,
//! the surface deflections commanded over the interval, optional attitude) and `dt_s`.
//! Output: a [`Diagnosis`]. Units: rad, rad/s, rad/s², s; body FRD.
//!
//! Fault flags use the bit values of the dialect's `FTC_FAULT_FLAGS` enum
//! (`dialect/mavftc.xml`); the numerical core does not depend on the dialect, so the values
//! are repeated here and a test in `link` checks that they agree.

use crate::estimate::Estimate;
use crate::model::FlightCondition;
use crate::{SurfaceVec, Vec3, MAX_SURFACES};

pub mod debounce;
pub mod gyro;
pub mod gyro_step;
pub mod indicator;
pub mod isolate;
pub mod params;
pub mod px4_rule;
pub mod residual;
pub mod scatter;
pub mod seed000;
pub mod selfcal;
pub mod supervisor;
mod verdict;

pub use params::{DiagnosisParams, DIAG_PARAMS};
pub use seed000::Seed000Diagnoser;

/// Bit values of `FTC_FAULT_FLAGS`.
pub mod flags {
    pub const ACTUATOR: u32 = 1;
    pub const GYRO: u32 = 2;
    pub const STUCK: u32 = 4;
    pub const HARDOVER: u32 = 8;
    pub const FLOAT: u32 = 16;
    pub const LOSS_OF_EFFECTIVENESS: u32 = 32;
    pub const GYRO_BIAS: u32 = 64;
    pub const GYRO_DRIFT: u32 = 128;
    pub const GYRO_STUCK: u32 = 256;
    pub const GYRO_NOISE: u32 = 512;
    pub const ADDITIVE: u32 = 1024;
    pub const TELEMETRY_LOSS: u32 = 2048;
    pub const AUTHORITY_EXCEEDED: u32 = 4096;
}

/// The faulty element, once isolated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Element {
    Surface(usize),
    /// Gyro axis 0 = p, 1 = q, 2 = r.
    Gyro(usize),
    /// Detected but not attributable to one element (e.g. an additive moment fault).
    Unknown,
}

/// What kind of fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultClass {
    Stuck,
    HardOver,
    Float,
    LossOfEffectiveness,
    GyroBias,
    GyroDrift,
    /// A moment fault not explained by one surface.
    Additive,
}

/// Per-step input.
#[derive(Debug, Clone, Copy)]
pub struct DiagnosisInput<'a> {
    pub t_s: f64,
    pub estimate: &'a Estimate,
    /// Measured rates (rad/s).
    pub gyro_rad_s: Vec3,
    /// Surface deflections commanded over the last interval (rad).
    pub surfaces_rad: SurfaceVec,
    /// Attitude (Euler ZYX, rad) if the source provides one.
    pub attitude_rad: Option<Vec3>,
}

/// Per-step output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Diagnosis {
    /// Bits of [`flags`].
    pub flags: u32,
    /// Whether a fault is detected (after debounce).
    pub detected: bool,
    /// Residual norm used for detection, and the threshold in force (same unit).
    pub residual_norm: f64,
    pub threshold: f64,
    pub element: Option<Element>,
    pub class: Option<FaultClass>,
    /// Kind-specific magnitude: η for LOE, angle (rad) for stuck/hard-over, bias (rad/s),
    /// drift (rad/s²); NaN if unknown.
    pub magnitude: f64,
    /// Effectiveness estimate per surface (1 = healthy).
    pub effectiveness: [f64; MAX_SURFACES],
    /// Suspected stuck position per surface (rad), NaN if none.
    pub stuck_rad: [f64; MAX_SURFACES],
    /// Gyro bias estimate (rad/s).
    pub gyro_bias_rad_s: Vec3,
}

impl Default for Diagnosis {
    fn default() -> Self {
        Self {
            flags: 0,
            detected: false,
            residual_norm: 0.0,
            threshold: f64::INFINITY,
            element: None,
            class: None,
            magnitude: f64::NAN,
            effectiveness: [1.0; MAX_SURFACES],
            stuck_rad: [f64::NAN; MAX_SURFACES],
            gyro_bias_rad_s: Vec3::zeros(),
        }
    }
}

/// The diagnoser seam. `step` must not allocate and must not read a clock.
pub trait Diagnoser: Send {
    fn name(&self) -> &'static str;
    fn reset(&mut self);
    fn step(&mut self, input: &DiagnosisInput, dt_s: f64) -> Diagnosis;
    /// Schedule the diagnoser's model (model terms, isolation columns) at the measured flight
    /// condition for the following steps; without a call the airframe's reference condition
    /// holds. Must not allocate; a no-op for diagnosers without a model.
    fn set_condition(&mut self, condition: &FlightCondition);
    /// Calibrating (e.g. while a flight-phase gate settles, its output discarded): learn the
    /// flight's nominal scatter whatever the detection says; when it ends, the detection starts
    /// from a fresh debounce with what was learnt. A no-op for diagnosers that learn nothing.
    fn set_calibrating(&mut self, _on: bool) {}
}
