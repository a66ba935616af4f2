//! The 1-σ uncertainty of a model's terms, and the band it gives the model's prediction.
//!
//! Input: a normalised airframe's `[normalised.sigma]` (rate damping per s, constant moment
//! rad/s², specific-force gain rad/s² per m/s²) and each surface's `sigma_accel_rad_s2_per_rad`
//! (rad/s² per rad), as `mavftc identify` writes them (standard errors of the fit; a term kept
//! from the template carries the template's allowance). Output: [`TermSigma::band`], per body
//! axis (FRD, rad/s²), the 1-σ bound on the error of `A(y) y + B u + Q` that those
//! uncertainties allow at rates `y` (rad/s) and deflections `u` (rad):
//!
//! ```text
//! band_i = Σ_j |σD_ij| |y_j| + Σ_j |σB_ij| |u_j| + |σc_i| + Σ_k |σK_ik| |a_k|
//! ```
//!
//! with `a = (a_y, a_z)` the specific force the model is scheduled at. Each term's errors are
//! taken as independent and added in absolute value (a bound, not an RMS). The uncertainties
//! are scheduled with their terms ([`super::schedule`]: damping × ρV/ρ0V0, control and
//! constant × q̄/q̄0). A model without any σ has no band ([`ControlModel::uncertainty_band`]
//! is zero). Contracts: `Copy`, no allocation.

use super::ControlModel;
use crate::{Airframe, Effectiveness, Mat3, SurfaceVec, Vec3};
use nalgebra::Matrix3x2;

/// The 1-σ uncertainties of one model's terms (the units of the terms they belong to).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TermSigma {
    /// Of the rate damping per unit inertia `I⁻¹ D` (1/s).
    pub damping: Mat3,
    /// Of each surface's column of `B` (rad/s² per rad).
    pub b: Effectiveness,
    /// Of the constant moment per unit inertia (rad/s²).
    pub constant: Vec3,
    /// Of the specific-force gain `K` (rad/s² per m/s², on a_y, a_z).
    pub specific_force: Matrix3x2<f64>,
    /// |σK| |a| at the condition scheduled (rad/s²).
    pub(crate) specific_force_band: Vec3,
}

impl TermSigma {
    /// The uncertainties an airframe carries, None if it carries none.
    pub fn of(af: &Airframe) -> Option<Self> {
        let n = af.normalised.as_ref();
        let file = n.and_then(|n| n.sigma.as_ref());
        let any_surface = af
            .surfaces
            .iter()
            .any(|s| s.sigma_accel_rad_s2_per_rad.is_some());
        if file.is_none() && !any_surface {
            return None;
        }
        let mut s = Self::default();
        if let Some(f) = file {
            if let Some(d) = f.rate_damping_per_s {
                s.damping = Mat3::from_fn(|i, j| d[i][j].abs());
            }
            if let Some(c) = f.constant_rad_s2 {
                s.constant = Vec3::from_fn(|i, _| c[i].abs());
            }
            if let Some(k) = f.specific_force_rad_s2_per_m_s2 {
                s.specific_force = Matrix3x2::from_fn(|i, j| k[i][j].abs());
            }
        }
        for (j, surf) in af.surfaces.iter().enumerate() {
            if let Some(b) = surf.sigma_accel_rad_s2_per_rad {
                for (i, v) in b.iter().enumerate() {
                    s.b[(i, j)] = v.abs();
                }
            }
        }
        s.specific_force_band = s.specific_force_term(&super::LEVEL_FLIGHT_SPECIFIC_FORCE_M_S2);
        Some(s)
    }

    /// |σK| |a| (rad/s²): the model's `K (a_y, a_z)` with both in absolute value.
    fn specific_force_term(&self, a: &Vec3) -> Vec3 {
        super::schedule::specific_force_term(&self.specific_force, &a.abs())
    }

    /// These uncertainties at a condition: damping × `k_damping`, control and constant ×
    /// `k_qbar`, the specific-force band at `a` (m/s², body FRD).
    pub(crate) fn scheduled(&self, k_damping: f64, k_qbar: f64, a: &Vec3) -> Self {
        Self {
            damping: self.damping * k_damping,
            b: self.b * k_qbar,
            constant: self.constant * k_qbar,
            specific_force: self.specific_force,
            specific_force_band: self.specific_force_term(a),
        }
    }

    /// The 1-σ band (rad/s² per axis) at rates `y` (rad/s) and deflections `u` (rad).
    pub fn band(&self, y: &Vec3, u: &SurfaceVec) -> Vec3 {
        self.damping * y.abs() + self.b * u.abs() + self.constant + self.specific_force_band
    }
}

impl ControlModel {
    /// The 1-σ band of this model's prediction at `y` (rad/s), `u` (rad): [`TermSigma::band`],
    /// zero for a model without uncertainties.
    pub fn uncertainty_band(&self, y: &Vec3, u: &SurfaceVec) -> Vec3 {
        self.sigma
            .as_ref()
            .map_or_else(Vec3::zeros, |s| s.band(y, u))
    }

    /// The uncertainties of this model's terms at its condition, if it has any.
    pub fn term_sigma(&self) -> Option<&TermSigma> {
        self.sigma.as_ref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::airframe::normalised::tests::NORMALISED_TOML;
    use crate::model::FlightCondition;

    /// The normalised schema's airframe: sigmas on the damping, constant and specific-force
    /// terms and the aileron's column (`[2, 0.1, 0.5]`), none on the elevator.
    fn identified() -> Airframe {
        Airframe::from_toml_str(NORMALISED_TOML, std::path::Path::new("n.toml")).expect("schema")
    }

    #[test]
    fn the_band_adds_each_terms_uncertainty_in_absolute_value() {
        let m = ControlModel::from_airframe(&identified());
        let y = Vec3::new(-0.4, 0.2, 0.1);
        let mut u = SurfaceVec::zeros();
        u[0] = -0.1;
        u[1] = 0.2;
        let band = m.uncertainty_band(&y, &u);
        // σD = [[0.1, 0, 0.1], [0, 0.2, 0], [0.1, 0, 0.1]], σc = 0.01, σK on a_z = 9.80665 at
        // level flight ([[0, 0.001], [0, 0.001], [0.001, 0]]: a_y = 0 there).
        let g = 9.80665;
        let want = Vec3::new(
            0.1 * 0.4 + 0.1 * 0.1 + 2.0 * 0.1 + 0.01 + 0.001 * g,
            0.2 * 0.2 + 0.1 * 0.1 + 0.01 + 0.001 * g,
            0.1 * 0.4 + 0.1 * 0.1 + 0.5 * 0.1 + 0.01,
        );
        assert!((band - want).norm() < 1e-12, "{band} vs {want}");
    }

    #[test]
    fn the_band_is_scheduled_with_its_terms_and_absent_without_sigma() {
        let m = ControlModel::from_airframe(&identified());
        let y = Vec3::new(1.0, 0.0, 0.0);
        let mut u = SurfaceVec::zeros();
        u[0] = 0.1;
        let c = |v: f64| FlightCondition {
            airspeed_m_s: v,
            density_kg_m3: 1.225,
            specific_force_m_s2: Some(Vec3::new(0.0, 0.0, -9.80665)),
            steady_attitude_rad: None,
        };
        let at_ref = m.scheduled(&c(25.0)).uncertainty_band(&y, &u);
        assert!((at_ref - m.uncertainty_band(&y, &u)).norm() < 1e-12);
        // At twice V0: damping ×2, control and constant ×4; the specific-force band as is.
        let b2 = m.scheduled(&c(50.0)).uncertainty_band(&y, &u);
        let yaw = 0.1 * 2.0 + 0.5 * 0.1 * 4.0 + 0.01 * 4.0;
        assert!((b2[2] - yaw).abs() < 1e-12, "{b2}");
        // Scheduling starts from the reference each time: it does not compound.
        let back = m.scheduled(&c(50.0)).scheduled(&c(25.0));
        assert!((back.uncertainty_band(&y, &u) - at_ref).norm() < 1e-12);
        let plain = ControlModel::from_airframe(&Airframe::cao2019());
        assert_eq!(plain.uncertainty_band(&y, &u), Vec3::zeros());
        assert!(plain.term_sigma().is_none());
    }
}
