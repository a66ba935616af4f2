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
//! Which estimator runs is `companion.estimator`, built on the airframe's control model by
//! `mavftc_core::build::estimator` (as the arena builds it).

use super::{Stage, Time};
use crate::config::Config;
use mavftc_core::actuator::{ActuatorBank, ActuatorModel};
use mavftc_core::build::{self, BuildError};
use mavftc_core::estimate::{Estimate, FaultEstimator, Sample};
use mavftc_core::model::ControlModel;
use mavftc_sitl::{Airframe, SurfaceVec, Vec3};

/// Input of [`SurfaceEstimator::step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorIn {
    /// Measured rates (rad/s).
    pub y: Vec3,
    /// Commanded deflections (rad).
    pub u_cmd: SurfaceVec,
}

/// The estimator stage.
pub struct SurfaceEstimator {
    estimator: Box<dyn FaultEstimator>,
    actuators: ActuatorBank,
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
        })
    }

    /// Forget the estimate (the actuator positions are re-set by the next `dt_s` = 0 step).
    pub fn reset(&mut self) {
        self.estimator.reset();
    }
}

impl Stage for SurfaceEstimator {
    type In = EstimatorIn;
    type Out = (Estimate, SurfaceVec);

    fn step(&mut self, input: &EstimatorIn, t: Time) -> (Estimate, SurfaceVec) {
        let u = if t.dt_s > 0.0 {
            self.actuators.step(&input.u_cmd, t.dt_s)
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
            t.dt_s,
        );
        (est, u)
    }
}
