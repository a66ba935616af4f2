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

use crate::model::FlightCondition;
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
    /// Schedule the model at the measured flight condition (`ControlModel::scheduled`) for
    /// the following steps; without a call the airframe's reference condition holds. Must
    /// not allocate. The estimator's state (x̂, f̂) is kept.
    fn set_condition(&mut self, condition: &FlightCondition);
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

/// What [`fly_model_sampled`] measured.
#[cfg(test)]
#[derive(Debug, Clone, Copy)]
pub(crate) struct SampledFlight {
    /// Mean of f̂ − f over the last second (rad/s²).
    pub bias_rad_s2: Vec3,
    /// Time after onset (s) from which ‖f̂ − f‖ stays below 10 % of ‖f‖; NaN if never.
    pub convergence_s: f64,
    /// Largest ‖f̂‖ seen (rad/s²): bounded for a stable observer.
    pub max_fault_rad_s2: f64,
}

/// Test helper: fly the control-oriented model itself (forward Euler at 0.5 ms) with
/// surfaces moving (sinusoids, held over each sample interval as telemetry reports them) and
/// the additive fault `f` from `onset_s`, sampled every `sample_dt_s` (telemetry rate) into
/// `est`, for `duration_s`.
#[cfg(test)]
pub(crate) fn fly_model_sampled(
    est: &mut dyn FaultEstimator,
    model: &crate::model::ControlModel,
    f: Vec3,
    onset_s: f64,
    duration_s: f64,
    sample_dt_s: f64,
) -> SampledFlight {
    let h = 0.5e-3;
    let sub = (sample_dt_s / h).round() as usize;
    let mut x = Vec3::new(0.1, 0.0, -0.1);
    let (mut t, mut bias, mut n_bias) = (0.0, Vec3::zeros(), 0.0_f64);
    let (mut converged_at, mut max_f) = (f64::NAN, 0.0_f64);
    let mut u = SurfaceVec::zeros();
    let mut k = 0usize;
    while t < duration_s {
        let e = est.step(
            &Sample {
                t_s: t,
                gyro_rad_s: x,
                surfaces_rad: u,
            },
            sample_dt_s,
        );
        let f_now = if t >= onset_s { f } else { Vec3::zeros() };
        let err = (e.fault_rad_s2 - f_now).norm();
        max_f = max_f.max(e.fault_rad_s2.norm());
        if t >= onset_s {
            if err < 0.1 * f.norm() {
                if converged_at.is_nan() {
                    converged_at = t - onset_s;
                }
            } else {
                converged_at = f64::NAN;
            }
        }
        if t >= duration_s - 1.0 {
            bias += e.fault_rad_s2 - f_now;
            n_bias += 1.0;
        }
        // The deflections applied over the next interval (reported with the next sample).
        for j in 0..model.n_surfaces() {
            u[j] = 0.05 * (1.3 * t + j as f64).sin();
        }
        for _ in 0..sub {
            let fk = if t >= onset_s { f } else { Vec3::zeros() };
            x += (model.rhs(&x, &u) + fk) * h;
            t += h;
        }
        k += 1;
        t = k as f64 * sub as f64 * h;
    }
    SampledFlight {
        bias_rad_s2: bias / n_bias.max(1.0),
        convergence_s: converged_at,
        max_fault_rad_s2: max_f,
    }
}
