//! Seed 001's high-gain observer, as an extended-state observer of seed 000's lumped fault.
//!
//! Input per step: a [`Sample`] (gyro y in rad/s, body FRD; the surface deflections applied
//! over the interval, rad) and `dt_s`. Output: an [`Estimate`] with x̂ (rad/s), f̂ (rad/s²) and
//! the residual x̂ − y (rad/s), so the same diagnoser runs on it as on the RBF observer.
//!
//! Per axis i, with the known part of the model φ(y, u) = A(y) y + B u + Q (seed 000 eq. 6)
//! and the fault as an extra state (x̂₂ ≈ f_i):
//!
//! ```text
//! x̂̇₁ = φ_i(y, u) + x̂₂ + (a1/ε) (y_i − x̂₁)
//! x̂̇₂ =              (a2/ε²) (y_i − x̂₁)
//! ```
//!
//! The estimation error obeys `ε η̇ = [[−a1, 1], [−a2, 0]] η + O(ε)` (η scaled errors), whose
//! characteristic polynomial is `λ² + a1 λ + a2`: Hurwitz iff a1 > 0 and a2 > 0; the poles are
//! those roots divided by ε, so the error is O(ε) and converges faster for smaller ε, at the
//! price of noise amplification (f̂ sees the gyro noise with gain ≈ a2/ε²·(…)) — seed 001's
//! trade-off. **(reading)** The seed's observer equations were lost in extraction; this is the
//! standard high-gain form whose error polynomial is the seed's `λ² + a1 λ + a2`.
//!
//! Discretisation: forward Euler over `dt_s` with the input applied over the interval and the
//! output error of the interval's first sample. Euler's error map
//! `[[1 − h a1/ε, h], [−h a2/ε², 1]]` is stable only for short steps (with a1 = 2, a2 = 1 at
//! h = ε/a1 its poles are a double 0.5; the former gain clamp at longer steps left them on the
//! unit circle, so f̂ oscillated undamped at 25-50 Hz telemetry). A sample interval longer
//! than ε / (2 max(a1, √a2)) (5 ms with the defaults: the built-in SITL's 250 Hz is one step,
//! unchanged) is therefore split into equal sub-steps, the measurement interpolated linearly
//! between the two samples and φ re-evaluated at it (the input held).
//!
//! Per-second and per-sample parameters: a1, a2 are dimensionless, ε is in seconds; none is
//! per sample, so the observer's poles (roots / ε, in 1/s) do not move with the telemetry rate.
//! The sub-step length follows from ε, a1, a2 alone.

use super::{Estimate, FaultEstimator, Sample};
use crate::model::ControlModel;
use crate::Vec3;

crate::param_set! {
    /// High-gain observer parameters (the `[highgain]` section). Defaults: a1 = 2, a2 = 1, a
    /// double root at −1 (critically damped, no overshoot of f̂ on a step); ε = 0.02 s, a
    /// double pole at −50 rad/s (an f̂ rise time ≈ 70 ms); the comparison with the RBF
    /// observer behind ε is in `docs/measurements.md`.
    ///
    /// `validate` checks the Hurwitz condition only (a1, a2, ε finite and > 0); the parameter
    /// file loader also checks the ranges ([`HighGainParams::check_ranges`]).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct HighGainParams in "highgain"
        validate: [Self::hurwitz] -> HighGainParamsError
    {
        a1: f64 = 2.0, "-", [1e-6, 1e6],
            "a1 of the Hurwitz polynomial λ² + a1 λ + a2 (seed 001)";
        a2: f64 = 1.0, "-", [1e-6, 1e6],
            "a2 of the Hurwitz polynomial λ² + a1 λ + a2 (seed 001)";
        /// The poles of the error dynamics are the polynomial's roots divided by ε.
        epsilon_s: f64 = 0.02, "s", [1e-5, 10.0],
            "high-gain scaling ε: poles at the roots / ε";
    }
}

/// Parameter specs (`highgain.<key>`), for the parameter file.
pub const HIGHGAIN_PARAMS: &[crate::params::ParamSpec] = HighGainParams::SPECS;

/// Why high-gain parameters were refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("parameter `highgain.{key}`: {reason}")]
pub struct HighGainParamsError {
    pub key: &'static str,
    pub reason: String,
}

impl HighGainParams {
    /// a1, a2 and ε finite and > 0: λ² + a1 λ + a2 is Hurwitz and the poles are finite.
    pub fn hurwitz(&self) -> Result<(), HighGainParamsError> {
        for (key, v) in [
            ("a1", self.a1),
            ("a2", self.a2),
            ("epsilon_s", self.epsilon_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(HighGainParamsError {
                    key,
                    reason: format!("must be finite and > 0 (Hurwitz: a1, a2 > 0), got {v}"),
                });
            }
        }
        Ok(())
    }
}

#[derive(Debug, Clone)]
pub struct HighGainObserver {
    model: ControlModel,
    p: HighGainParams,
    x1: Vec3,
    x2: Vec3,
    /// φ(y) without B u, from the previous step (rad/s²).
    partial: Vec3,
    y_prev: Vec3,
    primed: bool,
}

impl HighGainObserver {
    pub fn new(model: ControlModel, params: &HighGainParams) -> Result<Self, HighGainParamsError> {
        params.validate()?;
        Ok(Self {
            model,
            p: *params,
            x1: Vec3::zeros(),
            x2: Vec3::zeros(),
            partial: Vec3::zeros(),
            y_prev: Vec3::zeros(),
            primed: false,
        })
    }
}

impl HighGainObserver {
    /// Longest Euler step (s): ε / (2 max(a1, √a2)), where the error dynamics' Euler map
    /// has its poles well inside the unit circle.
    fn max_substep_s(&self) -> f64 {
        0.5 * self.p.epsilon_s / self.p.a1.max(self.p.a2.sqrt())
    }

    /// One Euler step of length `h_s` with the output error at the measurement `y` and the
    /// known part `self.partial + bu`.
    #[inline]
    fn euler(&mut self, y: &Vec3, bu: &Vec3, h_s: f64) {
        let e = y - self.x1;
        let k1 = (h_s * self.p.a1 / self.p.epsilon_s).min(1.0);
        let k2 = (h_s * h_s * self.p.a2 / (self.p.epsilon_s * self.p.epsilon_s)).min(1.0);
        let phi = self.partial + bu;
        self.x1 += (phi + self.x2) * h_s + e * k1;
        self.x2 += e * (k2 / h_s.max(1e-12));
    }
}

impl FaultEstimator for HighGainObserver {
    fn name(&self) -> &'static str {
        "highgain"
    }

    /// The model is scheduled and the pending known part φ(y) = A(y) y + Q of the last sample
    /// is recomputed with it.
    fn set_condition(&mut self, condition: &crate::model::FlightCondition) {
        self.model = self.model.scheduled(condition);
        if self.primed {
            self.partial = self.model.a(&self.y_prev) * self.y_prev + self.model.q();
        }
    }

    fn reset(&mut self) {
        self.x2 = Vec3::zeros();
        self.primed = false;
    }

    fn step(&mut self, s: &Sample, dt_s: f64) -> Estimate {
        let y = s.gyro_rad_s;
        if self.primed {
            // Propagate over the interval with the previous sample's output error and the
            // input applied during it; a long interval in equal sub-steps (module doc).
            let n = (dt_s / self.max_substep_s()).ceil().max(1.0);
            let h = dt_s / n;
            let bu = self.model.b() * s.surfaces_rad;
            for i in 0..n as usize {
                let y_i = if i == 0 {
                    self.y_prev
                } else {
                    let y_i = self.y_prev + (y - self.y_prev) * (i as f64 / n);
                    self.partial = self.model.a(&y_i) * y_i + self.model.q();
                    y_i
                };
                self.euler(&y_i, &bu, h);
            }
        } else {
            self.x1 = y;
            self.primed = true;
        }
        self.y_prev = y;
        self.partial = self.model.a(&y) * y + self.model.q();
        Estimate {
            x_hat_rad_s: self.x1,
            fault_rad_s2: self.x2,
            residual_rad_s: self.x1 - y,
            sensor_fault_rad_s: Vec3::zeros(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Airframe;

    #[test]
    fn estimates_a_step_fault_and_refuses_non_hurwitz() {
        let model = ControlModel::from_airframe(&Airframe::cao2019());
        let mut o = HighGainObserver::new(model, &HighGainParams::default()).unwrap();
        let f = Vec3::new(0.5, -0.3, 0.2);
        let est = crate::estimate::fly_model_with_fault(&mut o, &model, f, 500, 2000);
        assert!((est.fault_rad_s2 - f).norm() < 1e-2, "{}", est.fault_rad_s2);
        assert!(HighGainObserver::new(
            model,
            &HighGainParams {
                a2: -1.0,
                ..Default::default()
            }
        )
        .is_err());
    }

    /// Telemetry rates (1 ms built-in, 50, 40, 25 Hz): stable, unbiased, converging. Prints
    /// the figures (`cargo test -p mavftc-core --release low_rates -- --nocapture`).
    #[test]
    fn low_rates_highgain() {
        let model = ControlModel::from_airframe(&Airframe::cao2019());
        let f = Vec3::new(0.5, -0.3, 0.2);
        for dt in [1e-3, 4e-3, 20e-3, 25e-3] {
            let mut o = HighGainObserver::new(model, &HighGainParams::default()).unwrap();
            let r = crate::estimate::fly_model_sampled(&mut o, &model, f, 2.0, 8.0, dt);
            println!(
                "highgain dt {:>5.1} ms: bias {:.2e} rad/s2, converged {:.3} s, max |f| {:.3}",
                dt * 1e3,
                r.bias_rad_s2.norm(),
                r.convergence_s,
                r.max_fault_rad_s2
            );
            assert!(r.bias_rad_s2.norm() < 0.02 * f.norm(), "dt {dt}: {r:?}");
            assert!(r.convergence_s < 1.0, "dt {dt}: {r:?}");
            assert!(r.max_fault_rad_s2 < 2.0 * f.norm(), "dt {dt}: {r:?}");
        }
    }
}
