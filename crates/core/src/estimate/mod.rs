//! Fault estimators: one trait, one file per method.
//!
//! Input per step: a [`Sample`] — the gyro measurement `y` (rad/s, body FRD) at time
//! `t_s` and the surface deflections (rad) that were applied over the interval since the
//! previous sample — and `dt_s`, the time since the previous sample (s), taken from the
//! samples' own timestamps by the caller. Output: an [`Estimate`].
//!
//! Methods: [`rbf`] (seed 000, the RBF adaptive observer) and [`highgain`] (seed 001's
//! high-gain observer as an extended-state observer); any further method implements the
//! same trait.

pub mod highgain;
pub mod rbf;

use crate::{SurfaceVec, Vec3};

/// One telemetry sample, in domain units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Sample time (s) on the source's clock.
    pub t_s: f64,
    /// Measured body rates (rad/s, FRD).
    pub gyro_rad_s: Vec3,
    /// Surface deflections applied since the previous sample (rad).
    pub surfaces_rad: SurfaceVec,
}

/// What an estimator knows after a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Estimate {
    /// State estimate x̂ (rad/s).
    pub x_hat_rad_s: Vec3,
    /// Actuator/additive fault estimate f̂ (rad/s², the paper's `E f`).
    pub fault_rad_s2: Vec3,
    /// Output residual ŷ − y (rad/s).
    pub residual_rad_s: Vec3,
    /// Gyro (sensor) fault estimate (rad/s); zero for actuator-fault observers.
    pub sensor_fault_rad_s: Vec3,
}

/// The estimator seam. `step` must not allocate and must not read a clock.
pub trait FaultEstimator: Send {
    /// Short method name for reports.
    fn name(&self) -> &'static str;
    /// Forget everything; the next `step` starts from its measurement (its `dt_s` is ignored).
    fn reset(&mut self);
    /// Advance to `sample` (taken `dt_s` seconds after the previous one).
    fn step(&mut self, sample: &Sample, dt_s: f64) -> Estimate;
}

/// Test helper shared by the estimators' tests: fly the control-oriented model itself
/// (forward Euler at 1 ms, zero surfaces) with the additive fault `f` switched on at step
/// `onset_step`, feeding `est`; returns the last estimate.
#[cfg(test)]
pub(crate) fn fly_model_with_fault(
    est: &mut dyn FaultEstimator,
    model: &crate::model::ControlModel,
    f: Vec3,
    onset_step: usize,
    steps: usize,
) -> Estimate {
    let mut x = Vec3::new(0.1, 0.0, -0.1);
    let u = SurfaceVec::zeros();
    let dt = 1e-3;
    let mut out = Estimate::default();
    for k in 0..steps {
        out = est.step(
            &Sample {
                t_s: k as f64 * dt,
                gyro_rad_s: x,
                surfaces_rad: u,
            },
            dt,
        );
        let fk = if k >= onset_step { f } else { Vec3::zeros() };
        x += (model.rhs(&x, &u) + fk) * dt;
    }
    out
}
