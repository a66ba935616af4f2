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
//! Discretisation: forward Euler over `dt_s` with the input applied over the interval; stable
//! for `dt_s < ε / a1` roughly (checked by [`HighGainParams::validate`] against 1 ms… the
//! caller's dt is not known there, so `step` clamps the correction gains so that
//! `dt·a1/ε ≤ 1` and `dt²·a2/ε² ≤ 1`).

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

impl FaultEstimator for HighGainObserver {
    fn name(&self) -> &'static str {
        "highgain"
    }

    fn reset(&mut self) {
        self.x2 = Vec3::zeros();
        self.primed = false;
    }

    fn step(&mut self, s: &Sample, dt_s: f64) -> Estimate {
        let y = s.gyro_rad_s;
        if self.primed {
            // Propagate over the interval with the previous sample's output error and the
            // input applied during the interval.
            let e = self.y_prev - self.x1;
            let k1 = (dt_s * self.p.a1 / self.p.epsilon_s).min(1.0);
            let k2 = (dt_s * dt_s * self.p.a2 / (self.p.epsilon_s * self.p.epsilon_s)).min(1.0);
            let phi = self.partial + self.model.b() * s.surfaces_rad;
            self.x1 += (phi + self.x2) * dt_s + e * k1;
            self.x2 += e * (k2 / dt_s.max(1e-12));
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
}
