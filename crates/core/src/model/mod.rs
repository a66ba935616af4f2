//! Control-oriented model of the attitude plant (seed 000 eq. 6): `ẋ = A(x) x + B u + Q`.
//!
//! Inputs: an [`Airframe`](crate::Airframe) in either form, optionally a measured
//! [`FlightCondition`] ([`ControlModel::scheduled`], [`schedule`]). Outputs: `A(x)` (1/s),
//! `B` (rad/s² per rad of each surface), `Q` (rad/s²), all in body FRD, `x = [p, q, r]` in
//! rad/s. `Q` holds the constant moments (`C_l0 + C_lβ β`, `C_M1 + C_mα α`, `C_n0 + C_nβ β`)
//! and, in the normalised form, the specific-force term `K (a_y, a_z)`.
//!
//! **(reading)** The printed eq. 7 lost its signs in extraction, so the factorisation is
//! derived from eq. 3 itself: with inertia `I`, the rate-damping moment `D x`
//! (`D` from `C_lp, C_lr, C_mq, C_nr`), the control moment `M_δ u` and the constant moment
//! `M_0` (`C_lβ β`, `C_M1 + C_mα α`, `C_nβ β`),
//!
//! ```text
//! I⁻¹ (M − x × I x) = I⁻¹ (D − [x]ₓ I) x + I⁻¹ M_δ u + I⁻¹ M_0
//!                      \______A(x)_____/   \__B__/     \_Q_/
//! ```
//!
//! which equals the right-hand side of eq. 3 for every x and u (tested against the
//! independent implementation in `mavftc_sitl::plant`, whose tests hold the check).
//!
//! A normalised airframe (`airframe::normalised`) gives `I⁻¹ D`, `I⁻¹ M_δ` and `I⁻¹ M_0`
//! directly; it is held in the same matrices with its inertia shape as `I` (identity and no
//! gyroscopic term without one), so both forms give the same `A`, `B`, `Q` (tested).

pub mod schedule;
pub mod sigma;

pub use schedule::{FlightCondition, AIRSPEED_FLOOR_M_S, LEVEL_FLIGHT_SPECIFIC_FORCE_M_S2};
pub use sigma::TermSigma;

use crate::airframe::Form;
use crate::{Airframe, Effectiveness, Mat3, SurfaceVec, Vec3};
use nalgebra::Matrix3x2;

/// Skew-symmetric cross-product matrix: `skew(a) b = a × b`.
#[inline]
pub fn skew(a: &Vec3) -> Mat3 {
    Mat3::new(0.0, -a[2], a[1], a[2], 0.0, -a[0], -a[1], a[0], 0.0)
}

/// The model matrices of one airframe at its flight condition. Plain data, `Copy`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlModel {
    n_surfaces: usize,
    inertia: Mat3,
    inertia_inv: Mat3,
    /// Rate-damping moment per rad/s (N·m·s/rad).
    damping: Mat3,
    b: Effectiveness,
    q: Vec3,
    /// Whether `A(x)` has the rigid-body term `−I⁻¹ [x]ₓ I` (false for a rate-loop model).
    gyroscopic: bool,
    /// The unscheduled matrices and the reference condition ([`schedule`]).
    reference: Option<schedule::Reference>,
    /// The 1-σ uncertainties of the terms at this condition ([`sigma`]), if the airframe has
    /// them.
    sigma: Option<TermSigma>,
}

/// Relative errors applied to a model to study mismatch (1.0 = exact).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mismatch {
    /// Factor on every inertia term.
    pub inertia: f64,
    /// Factor on the rate-damping derivatives.
    pub damping: f64,
    /// Factor on the control derivatives.
    pub control: f64,
}

impl Default for Mismatch {
    fn default() -> Self {
        Self {
            inertia: 1.0,
            damping: 1.0,
            control: 1.0,
        }
    }
}

impl ControlModel {
    /// The model of a validated airframe of either form, at its reference condition.
    pub fn from_airframe(af: &Airframe) -> Self {
        Self::with_mismatch(af, &Mismatch::default())
    }

    /// The model an estimator would hold if its airframe data were off by `mm`.
    pub fn with_mismatch(af: &Airframe, mm: &Mismatch) -> Self {
        match (af.form(), af.dimensional()) {
            (Form::Dimensional, Ok(d)) => Self::dimensional(af, &d, mm),
            _ => Self::normalised(af, mm),
        }
    }

    /// From the dimensional data (seed 000 eqs. 3-5).
    fn dimensional(af: &Airframe, d: &crate::airframe::Dimensional, mm: &Mismatch) -> Self {
        let inertia = d.inertia() * mm.inertia;
        // Invertibility is guaranteed by airframe validation.
        let inertia_inv = inertia.try_inverse().unwrap_or_else(Mat3::zeros);
        let qs = d.dynamic_pressure_pa() * d.geometry.wing_area_m2;
        let (b, c, v) = (
            d.geometry.wing_span_m,
            d.geometry.mean_chord_m,
            d.flight.airspeed_m_s,
        );
        let a = d.aero;
        let damping = Mat3::new(
            qs * b * a.cl_p * b / (2.0 * v),
            0.0,
            qs * b * a.cl_r * b / (2.0 * v),
            0.0,
            qs * c * a.cm_q * c / (2.0 * v),
            0.0,
            0.0,
            0.0,
            qs * b * a.cn_r * b / (2.0 * v),
        ) * mm.damping;
        let mut m_delta = Effectiveness::zeros();
        for j in 0..af.n_surfaces() {
            let [cl, cm, cn] = d.surface_coefficients(j);
            m_delta[(0, j)] = qs * b * cl * mm.control;
            m_delta[(1, j)] = qs * c * cm * mm.control;
            m_delta[(2, j)] = qs * b * cn * mm.control;
        }
        let (alpha, beta) = (d.flight.alpha_rad, d.flight.beta_rad);
        let m0 = Vec3::new(
            qs * b * (a.cl_0 + a.cl_beta * beta),
            qs * c * (a.cm_0 + a.cm_alpha * alpha),
            qs * b * (a.cn_0 + a.cn_beta * beta),
        );
        let model = Self {
            n_surfaces: af.n_surfaces(),
            inertia,
            inertia_inv,
            damping,
            b: inertia_inv * m_delta,
            q: inertia_inv * m0,
            gyroscopic: true,
            reference: None,
            sigma: None,
        };
        let reference = schedule::Reference::of(
            &model,
            d.flight.airspeed_m_s,
            d.flight.air_density_kg_m3,
            Matrix3x2::zeros(),
        );
        Self {
            reference: Some(reference),
            ..model
        }
    }

    /// From the `[normalised]` data: `I` = the inertia shape (identity, no gyroscopic term,
    /// without one), `D` = `I · rate_damping`, so that `I⁻¹ D` is the file's matrix; `B` and
    /// `Q` as given, `Q` including `K` at [`LEVEL_FLIGHT_SPECIFIC_FORCE_M_S2`]. `mm.inertia`
    /// divides every per-inertia term (as a larger `I` would), the others multiply theirs.
    fn normalised(af: &Airframe, mm: &Mismatch) -> Self {
        let Some(n) = &af.normalised else {
            return Self::rate_loop(1.0);
        };
        let (inertia, gyroscopic) = match n.inertia_shape() {
            Some(i) => (i, true),
            None => (Mat3::identity(), false),
        };
        let inertia_inv = inertia.try_inverse().unwrap_or_else(Mat3::identity);
        let d = Mat3::from_fn(|i, j| n.rate_damping_per_s[i][j]) * (mm.damping / mm.inertia);
        let mut b = Effectiveness::zeros();
        for (j, s) in af.surfaces.iter().enumerate() {
            let a = s.accel_rad_s2_per_rad.unwrap_or([0.0; 3]);
            for i in 0..3 {
                b[(i, j)] = a[i] * mm.control / mm.inertia;
            }
        }
        let k = Matrix3x2::from_fn(|i, j| n.specific_force_rad_s2_per_m_s2[i][j] / mm.inertia);
        let c0 = Vec3::from_fn(|i, _| n.constant_rad_s2[i] / mm.inertia);
        let model = Self {
            n_surfaces: af.n_surfaces(),
            inertia,
            inertia_inv,
            damping: inertia * d,
            b,
            q: c0 + schedule::specific_force_term(&k, &LEVEL_FLIGHT_SPECIFIC_FORCE_M_S2),
            gyroscopic,
            reference: None,
            sigma: TermSigma::of(af),
        };
        let mut reference = schedule::Reference::of(
            &model,
            n.reference_airspeed_m_s,
            n.reference_density_kg_m3,
            k,
        );
        reference.q_aero = c0;
        Self {
            reference: Some(reference),
            ..model
        }
    }

    /// The closed rate loop of an autopilot as a control-oriented model:
    /// `ẋ = −x/τ + x_sp/τ` per axis, so `A = −I/τ`, `B = [I/τ, 0]` (the three "surfaces"
    /// are the rate setpoints p, q, r in rad/s), `Q = 0`. The companion's FTC acts on it.
    pub fn rate_loop(tau_s: f64) -> Self {
        let mut b = Effectiveness::zeros();
        for i in 0..3 {
            b[(i, i)] = 1.0 / tau_s;
        }
        Self {
            n_surfaces: 3,
            inertia: Mat3::identity(),
            inertia_inv: Mat3::identity(),
            damping: -Mat3::identity() / tau_s,
            b,
            q: Vec3::zeros(),
            gyroscopic: false,
            reference: None,
            sigma: None,
        }
    }

    /// `A(x)` (1/s).
    #[inline]
    pub fn a(&self, x: &Vec3) -> Mat3 {
        if self.gyroscopic {
            self.inertia_inv * (self.damping - skew(x) * self.inertia)
        } else {
            self.inertia_inv * self.damping
        }
    }

    /// The rate-damping part of `A(x) x`: `I⁻¹ D x` (rad/s²).
    #[inline]
    pub fn damping_term(&self, x: &Vec3) -> Vec3 {
        self.inertia_inv * (self.damping * x)
    }

    /// The gyroscopic (rigid-body) part of `A(x) x`: `−I⁻¹ (x × I x)` (rad/s²); zero for a
    /// rate-loop model. `damping_term(x) + gyroscopic_term(x) = A(x) x`.
    #[inline]
    pub fn gyroscopic_term(&self, x: &Vec3) -> Vec3 {
        if self.gyroscopic {
            -(self.inertia_inv * (skew(x) * (self.inertia * x)))
        } else {
            Vec3::zeros()
        }
    }

    /// `B` (rad/s² per rad).
    #[inline]
    pub fn b(&self) -> &Effectiveness {
        &self.b
    }

    /// `Q` (rad/s²).
    #[inline]
    pub fn q(&self) -> &Vec3 {
        &self.q
    }

    pub fn n_surfaces(&self) -> usize {
        self.n_surfaces
    }

    /// `A(x) x + B u + Q` (rad/s²).
    #[inline]
    pub fn rhs(&self, x: &Vec3, u: &SurfaceVec) -> Vec3 {
        self.a(x) * x + self.b * u + self.q
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]
        #[test]
        fn damping_plus_gyroscopic_is_a_x(
            p in -5.0f64..5.0, q in -5.0f64..5.0, r in -5.0f64..5.0,
        ) {
            let model = ControlModel::from_airframe(&Airframe::cao2019());
            let x = Vec3::new(p, q, r);
            let split = model.damping_term(&x) + model.gyroscopic_term(&x);
            prop_assert!((split - model.a(&x) * x).norm() <= 1e-12 * (1.0 + split.norm()));
        }
    }

    #[test]
    fn b_has_full_row_rank() {
        let m = ControlModel::from_airframe(&Airframe::cao2019());
        let bbt = m.b() * m.b().transpose();
        assert!(bbt.determinant().abs() > 1e-3);
    }
}
