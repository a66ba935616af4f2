//! Stage 2, the surface-side fault estimator: gyro and commanded deflections in, the fault
//! estimate f̂ out.
//!
//! Input: the gyro `y` (rad/s, FRD) and the surface deflections commanded by the autopilot
//! (rad, airframe order, from its servo outputs), at the sample's [`Time`]. The commands pass
//! through the airframe's actuator model (`ActuatorModel::Real`: lag, rate and position
//! limits) so the estimator sees the surface positions rather than the commands; with
//! `dt_s` = 0 (first sample, after a reset) the positions are set to the commands.
//! Output: the [`Estimate`] (f̂ in rad/s²) and the positions used (rad).
//!
//! The stage is not stepped while the servo outputs are too old (`max_sample_age_s`): it
//! holds. Its time step is the time since its own last step (µs timestamps), which is the
//! sample's `dt_s` when no sample was held; a hold longer than the `gap_reset_s` in force
//! (`EstimatorIn::gap_reset_s`: `companion.gap_reset_s` scaled by the measured sample
//! interval, the value ingest uses, see `ingest::timing`) restarts the estimator as a gap
//! does (`dt_s` = 0).
//!
//! Which estimator runs is `companion.estimator`, built on the airframe's control model by
//! `mavftc_core::build::estimator` (as the arena builds it).

use super::{Stage, Time};
use crate::config::Config;
use mavftc_core::actuator::{ActuatorBank, ActuatorModel};
use mavftc_core::build::{self, BuildError};
use mavftc_core::estimate::{Estimate, FaultEstimator, Sample};
use mavftc_core::model::{ControlModel, FlightCondition};
use mavftc_sitl::{Airframe, SurfaceVec, Vec3};

/// Input of [`SurfaceEstimator::step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorIn {
    /// Measured rates (rad/s).
    pub y: Vec3,
    /// Commanded deflections (rad).
    pub u_cmd: SurfaceVec,
    /// The gap reset in force (s, `ingest::timing`): a longer own step restarts.
    pub gap_reset_s: f64,
}

/// The estimator stage.
pub struct SurfaceEstimator {
    estimator: Box<dyn FaultEstimator>,
    actuators: ActuatorBank,
    /// Timestamp (µs) of the last step; None after a reset.
    last_us: Option<u64>,
}

impl SurfaceEstimator {
    pub fn new(airframe: &Airframe, cfg: &Config) -> Result<Self, BuildError> {
        let model = ControlModel::from_airframe(airframe);
        Ok(Self {
            estimator: build::estimator(
                cfg.companion.estimator,
                model,
                &cfg.observer,
                &cfg.highgain,
            )?,
            actuators: ActuatorBank::new(airframe, ActuatorModel::Real),
            last_us: None,
        })
    }

    /// The flight condition the model is scheduled at from the next step on (see
    /// `mavftc_core::model::schedule`).
    pub fn set_condition(&mut self, c: &FlightCondition) {
        self.estimator.set_condition(c);
    }

    /// Forget the estimate (the actuator positions are re-set by the next `dt_s` = 0 step).
    pub fn reset(&mut self) {
        self.estimator.reset();
        self.last_us = None;
    }
}

impl Stage for SurfaceEstimator {
    type In = EstimatorIn;
    type Out = (Estimate, SurfaceVec);

    fn step(&mut self, input: &EstimatorIn, t: Time) -> (Estimate, SurfaceVec) {
        let dt_s = own_dt_s(self.last_us, t);
        let dt_s = if dt_s > input.gap_reset_s {
            self.estimator.reset();
            0.0
        } else {
            dt_s
        };
        self.last_us = Some(t.sample_us);
        let u = if dt_s > 0.0 {
            self.actuators.step(&input.u_cmd, dt_s)
        } else {
            self.actuators.set_positions(&input.u_cmd);
            input.u_cmd
        };
        let est = self.estimator.step(
            &Sample {
                t_s: t.sample_s(),
                gyro_rad_s: input.y,
                surfaces_rad: u,
            },
            dt_s,
        );
        (est, u)
    }
}

/// The time step (s) of a stage last stepped at `last_us`: 0 after a reset (`t.dt_s` = 0),
/// the time since its last step if it was stepped before (longer than `t.dt_s` after a hold),
/// else `t.dt_s`.
pub(super) fn own_dt_s(last_us: Option<u64>, t: Time) -> f64 {
    match last_us {
        _ if t.dt_s <= 0.0 => 0.0,
        Some(l) if t.sample_us > l => (t.sample_us - l) as f64 * 1e-6,
        _ => t.dt_s,
    }
}
