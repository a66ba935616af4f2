//! Stage 3, the diagnoser: the estimate, gyro, surface positions and attitude in, the
//! [`Diagnosis`] out.
//!
//! Input: the estimator's [`Estimate`], the gyro (rad/s), the surface positions the estimator
//! used (rad) and the latest attitude (Euler ZYX, rad) if any, at the sample's [`Time`].
//! Output: the diagnosis in force. Diagnosis waits `companion.warmup_s` (sample time) after a
//! start or a reset for the observers to converge; until then the last diagnosis is held
//! (the default one at start).
//!
//! Which diagnoser runs is `companion.diagnoser`, built by `mavftc_core::build::diagnoser`
//! on the airframe's control model and surface limits (as the arena builds it). The companion
//! reads only the [`Diagnoser`] trait and its [`Diagnosis`].

use super::{Stage, Time};
use crate::config::Config;
use mavftc_core::build::{self, BuildError};
use mavftc_core::diagnose::{Diagnoser, Diagnosis, DiagnosisInput};
use mavftc_core::estimate::Estimate;
use mavftc_core::model::ControlModel;
use mavftc_sitl::{Airframe, SurfaceVec, Vec3};

/// Input of [`DiagnoserStage::step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiagnoserIn {
    pub est: Estimate,
    /// Measured rates (rad/s).
    pub y: Vec3,
    /// Surface positions (rad).
    pub u: SurfaceVec,
    /// Attitude (Euler ZYX, rad).
    pub attitude: Option<Vec3>,
}

/// The diagnoser stage.
pub struct DiagnoserStage {
    diagnoser: Box<dyn Diagnoser>,
    warmup_s: f64,
    /// Diagnosis starts at this sample time (µs) after a start or reset.
    warm_until_us: Option<u64>,
    diag: Diagnosis,
}

impl DiagnoserStage {
    pub fn new(airframe: &Airframe, cfg: &Config) -> Result<Self, BuildError> {
        let model = ControlModel::from_airframe(airframe);
        let limits: Vec<f64> = airframe.surfaces.iter().map(|s| s.limit_rad).collect();
        Ok(Self {
            diagnoser: build::diagnoser(
                cfg.companion.diagnoser,
                model,
                &limits,
                &cfg.diagnosis,
                &cfg.observer,
            )?,
            warmup_s: cfg.companion.warmup_s,
            warm_until_us: None,
            diag: Diagnosis::default(),
        })
    }

    /// Forget the diagnoser's state and start a new warm-up (the diagnosis in force is kept
    /// until the warm-up ends).
    pub fn reset(&mut self) {
        self.warm_until_us = None;
        self.diagnoser.reset();
    }
}

impl Stage for DiagnoserStage {
    type In = DiagnoserIn;
    type Out = Diagnosis;

    fn step(&mut self, input: &DiagnoserIn, t: Time) -> Diagnosis {
        let time_us = t.sample_us;
        let warm = *self
            .warm_until_us
            .get_or_insert(time_us + (self.warmup_s * 1e6) as u64);
        let d = DiagnosisInput {
            t_s: t.sample_s(),
            estimate: &input.est,
            gyro_rad_s: input.y,
            surfaces_rad: input.u,
            attitude_rad: input.attitude,
        };
        if time_us >= warm {
            self.diag = self.diagnoser.step(&d, t.dt_s);
        }
        self.diag
    }
}
