//! Seed 000's robust active fault-tolerant controller (eqs. 23-25) and the contrast
//! controller without fault compensation (eq. 30), as one law with two variants.
//!
//! Inputs per step (body FRD): the reference `x_r` (rad/s) and `ẋ_r` (rad/s²), the measured
//! rates `y` (rad/s), the estimate f̂ (rad/s²), `dt_s` (s) and the previous step's unattained
//! demand (rad/s²). Output: [`ControlTerms`]: the virtual command `v` (rad/s²) for the
//! allocator, with its compensation and robust parts, and the tracking error `e` (rad/s).
//!
//! ```text
//! e = y − x_r
//! v = ẋ_r − λ1 e − λ2 ∫e − A(y) y − Q − E f̂ − E u_rc           (FTC, eq. 23; u = B⁺ v)
//! s̄ = E⁻¹ (e + λ1 ∫e + λ2 ∬e),   u_rc = (k² + 1)/(2k²) s̄        (eq. 25)
//! v = ẋ_r − λ1 e − λ2 ∫e − A(y) y − Q                             (contrast, eq. 30)
//! ```
//!
//! With ideal surfaces (`B u = v` exactly) the closed loop is
//! `ė = −λ1 e − λ2 ∫e − u_rc + (f − f̂) + r`: `u_rc` acts on the integral sliding
//! variable `s̄` and attenuates the residual `Δ = f + E⁻¹ r − f̂` with level `k`.
//!
//! Integrators use forward sums over the sample interval `dt_s`. With `anti_windup` (the
//! surface-saturation-aware variant) the integrators of an axis are frozen while the
//! allocator reports that the previous demand on that axis was not attained (clamping),
//! so that saturated surfaces do not wind up `∫e` and `∬e`.

use super::{ControlTerms, Controller, Reference};
use crate::estimate::Estimate;
use crate::model::ControlModel;
use crate::params::FtcParams;
use crate::Vec3;

/// Which law.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FtcVariant {
    /// Eq. 23 with f̂ and u_rc.
    Robust,
    /// Eq. 30: no fault compensation, no robust term.
    Contrast,
}

#[derive(Debug, Clone)]
pub struct FtcController {
    model: ControlModel,
    params: FtcParams,
    variant: FtcVariant,
    int_e: Vec3,
    int2_e: Vec3,
}

impl FtcController {
    pub fn new(model: ControlModel, params: FtcParams, variant: FtcVariant) -> Self {
        Self {
            model,
            params,
            variant,
            int_e: Vec3::zeros(),
            int2_e: Vec3::zeros(),
        }
    }

    /// ∫e (rad) and ∬e (rad·s).
    pub fn integrals(&self) -> (Vec3, Vec3) {
        (self.int_e, self.int2_e)
    }
}

impl Controller for FtcController {
    fn name(&self) -> &'static str {
        match self.variant {
            FtcVariant::Robust => "ftc",
            FtcVariant::Contrast => "contrast",
        }
    }

    fn reset(&mut self) {
        self.int_e = Vec3::zeros();
        self.int2_e = Vec3::zeros();
    }

    fn step(
        &mut self,
        r: &Reference,
        y: &Vec3,
        est: &Estimate,
        dt_s: f64,
        unattained: &Vec3,
    ) -> ControlTerms {
        let p = &self.params;
        let e = y - r.rates_rad_s;
        for i in 0..3 {
            // Clamping anti-windup: an axis whose last demand was not attained does not
            // integrate. (Freezing only when e would wind further was tried and tracked worse
            // on the saturated seed-000 run: the sign-conditional rule lets ∬e keep growing.)
            let saturated = unattained[i].abs() > 1e-9;
            if !(p.anti_windup && saturated) {
                self.int_e[i] += e[i] * dt_s;
                self.int2_e[i] += self.int_e[i] * dt_s;
            }
        }
        let nominal = r.rates_dot_rad_s2
            - p.lambda1 * e
            - p.lambda2 * self.int_e
            - self.model.a(y) * y
            - self.model.q();
        let (compensation, robust) = match self.variant {
            FtcVariant::Robust => {
                let s_bar = e + p.lambda1 * self.int_e + p.lambda2 * self.int2_e;
                let u_rc = (p.k * p.k + 1.0) / (2.0 * p.k * p.k) * s_bar;
                (-est.fault_rad_s2, -u_rc)
            }
            FtcVariant::Contrast => (Vec3::zeros(), Vec3::zeros()),
        };
        ControlTerms {
            virtual_rad_s2: nominal + compensation + robust,
            compensation_rad_s2: compensation,
            robust_rad_s2: robust,
            error_rad_s: e,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Airframe;

    #[test]
    fn closed_loop_identity_with_ideal_allocation() {
        // With B u = v, the model's ẋ = A y + Q + v + f; check ė = −λ1 e − λ2 ∫e − u_rc + f − f̂.
        let model = ControlModel::from_airframe(&Airframe::cao2019());
        let mut c = FtcController::new(model, FtcParams::default(), FtcVariant::Robust);
        let y = Vec3::new(0.2, -0.1, 0.3);
        let r = Reference {
            rates_rad_s: Vec3::new(0.1, 0.0, 0.2),
            rates_dot_rad_s2: Vec3::new(0.5, 0.1, -0.2),
        };
        let est = Estimate {
            fault_rad_s2: Vec3::new(0.3, 0.2, 0.1),
            ..Default::default()
        };
        let t = c.step(&r, &y, &est, 0.0, &Vec3::zeros());
        let f = Vec3::new(0.4, 0.1, 0.0);
        let x_dot = model.a(&y) * y + model.q() + t.virtual_rad_s2 + f;
        let e = y - r.rates_rad_s;
        let p = FtcParams::default();
        let u_rc = (p.k * p.k + 1.0) / (2.0 * p.k * p.k) * e;
        let e_dot_expect = -p.lambda1 * e - u_rc + f - est.fault_rad_s2;
        assert!((x_dot - r.rates_dot_rad_s2 - e_dot_expect).norm() < 1e-12);
    }

    #[test]
    fn contrast_ignores_the_estimate() {
        let model = ControlModel::from_airframe(&Airframe::cao2019());
        let mut c = FtcController::new(model, FtcParams::default(), FtcVariant::Contrast);
        let est = Estimate {
            fault_rad_s2: Vec3::new(9.0, 9.0, 9.0),
            ..Default::default()
        };
        let t1 = c.step(
            &Reference::default(),
            &Vec3::zeros(),
            &est,
            0.0,
            &Vec3::zeros(),
        );
        assert_eq!(t1.compensation_rad_s2, Vec3::zeros());
    }
}
