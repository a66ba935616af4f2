//! Gyro-bias hypotheses of the [`super::Isolator`]: a rate-gyro bias seen through the model
//! residual, for an attitude source that integrates the same gyro (an EKF, a DCM AHRS), where
//! the attitude-based [`crate::diagnose::gyro::GyroMonitor`] sees nothing.
//!
//! Inputs per step: the fault signature `s` (rad/s², body FRD, the same as the surfaces'),
//! the signature columns `d_i` (rad/s² per rad/s, body FRD, from [`bias_signature_columns`]
//! at the measured rate `y`), the window's forgetting factor. Output: [`GyroVerdict`] (axis
//! 0 = p, 1 = q, 2 = r; bias b̂ in rad/s as the gyro reads it, `y = x + b`; fit quality).
//!
//! With a bias b on axis i the observer, fed `y = x + b e_i`, attributes to the lumped
//! fault what the model predicts at `y` but the plant does at `x`:
//!
//! ```text
//! f̂ ≈ A(x) x − A(y) y = −J(y) e_i b + O(b²),   J(y) = ∂(A(y) y)/∂y = I⁻¹ D + ∂G/∂y
//! ```
//!
//! (`I⁻¹ D` the damping matrix, `G(y) = −I⁻¹ (y × I y)` the gyroscopic term, whose
//! Jacobian is exact by polarisation: `∂G/∂y · h = G(y + h) − G(y) − G(h)`). So
//! `s(k) ≈ d_i(k) b` with `d_i = −J(y_k) e_i`, a direction fixed by the airframe (the
//! gyroscopic part moves it with y), and — unlike a surface fault `B_j (δ_actual − δ_cmd)` —
//! independent of the commands. `b_i` is fitted by least squares over the same
//! exponentially weighted window as the surfaces, from `Σ‖d_i‖²` and `Σ d_iᵀ s` (no
//! buffers); the fit quality is `(Σ d_iᵀ s)² / (Σ‖d_i‖² Σ‖s‖²)`, the fraction of the
//! signature's energy explained, as for the surfaces.
//!
//! In steady flight a gyro bias and a surface fault can look alike (the autopilot holds a
//! deflection that the model reads as a missing moment, the same one a float or a stuck
//! surface would leave), so the gyro is chosen over the best surface hypothesis only when
//! both hold (see [`super::Isolator::gyro_verdict`]):
//!
//! 1. the gyro axis explains at least `isolation_fit` of the signature and clearly more than
//!    the best surface: what it leaves unexplained is below [`GYRO_RES_RATIO`] × what the
//!    surface leaves (as `loe_ratio` does between LOE and stuck), and
//! 2. that surface still works: over the window its commands moved enough
//!    ([`EXCITATION_MIN`]) to tell, and the moment it makes follows them — the affine fit
//!    `B_jᵀ s ≈ β_j (κ δ_cmd,j + c)` gives an incremental effectiveness `1 + κ` within
//!    [`WORKS_TOL`] of 1 (a stuck, hard-over or floating surface gives κ ≈ −1, a loss of
//!    effectiveness η gives κ ≈ η − 1; a gyro bias, uncorrelated with the commands, κ ≈ 0).

use crate::model::ControlModel;
use crate::{Mat3, Vec3};

/// The gyro axis must leave unexplained less than this fraction of what the best surface
/// leaves (both as fractions of the signature's energy). A surface fault fits its own
/// column better than any gyro axis, so the gyro wins only on a signature that no surface
/// explains as well; the unexplained part of a gyro bias's best surface fit is what the
/// commands' motion adds (a surface's signature would follow it), which is small against
/// the bias over a short window, hence a ratio rather than an absolute margin.
pub const GYRO_RES_RATIO: f64 = 0.5;

/// Largest |κ| (κ = incremental effectiveness − 1 of the best surface, from the affine fit
/// of its signature component on its command) for that surface to count as working: wider
/// than twice the ±20 % effectiveness model error the detector allows, narrower than a 50 %
/// loss of effectiveness (κ = −0.5) and far from stuck/float (κ = −1).
pub const WORKS_TOL: f64 = 0.4;

/// Least command excitation for the works test: the energy `β_j Σ (δ_cmd,j − δ̄)²`
/// (rad/s²)² that the surface's command variation moves, as a fraction of the signature's
/// energy `Σ‖s‖²` (0.01: a command motion of ≈ 10 % of the signature in amplitude). Below
/// it κ is not measurable and the surface keeps the verdict.
pub const EXCITATION_MIN: f64 = 0.01;

/// A gyro-bias isolation result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroVerdict {
    /// Gyro axis 0 = p, 1 = q, 2 = r.
    pub axis: usize,
    /// Fitted bias b̂ (rad/s), as the gyro reads it (measured = true + b̂).
    pub bias_rad_s: f64,
    /// Fraction of the signature's energy explained.
    pub fit: f64,
}

/// The signature columns `d_i = −J(y) e_i` (rad/s² per rad/s; column i for gyro axis i) of
/// `model` at the measured rate `y` (rad/s). No allocation.
pub fn bias_signature_columns(model: &ControlModel, y: &Vec3) -> Mat3 {
    let g_y = model.gyroscopic_term(y);
    let mut cols = Mat3::zeros();
    for i in 0..3 {
        let e = Vec3::ith(i, 1.0);
        let dg = model.gyroscopic_term(&(y + e)) - g_y - model.gyroscopic_term(&e);
        cols.set_column(i, &-(model.damping_term(&e) + dg));
    }
    cols
}

/// Exponentially weighted sufficient statistics of the three gyro-axis fits.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct GyroSums {
    /// Σ‖d_i‖² per axis.
    dd: [f64; 3],
    /// Σ d_iᵀ s per axis.
    ds: [f64; 3],
}

impl GyroSums {
    /// Forget by `w` and add one sample.
    pub(super) fn push(&mut self, cols: &Mat3, s: &Vec3, w: f64) {
        for i in 0..3 {
            let d = cols.column(i);
            self.dd[i] = self.dd[i] * w + d.norm_squared();
            self.ds[i] = self.ds[i] * w + d.dot(s);
        }
    }

    /// The best axis for a signature energy `ff` = Σ‖s‖² over the same window.
    pub(super) fn best(&self, ff: f64) -> Option<GyroVerdict> {
        let mut best: Option<GyroVerdict> = None;
        for i in 0..3 {
            if !(self.dd[i] > 0.0 && ff > 0.0) {
                continue;
            }
            let b = self.ds[i] / self.dd[i];
            let fit = (self.ds[i] * b / ff).clamp(0.0, 1.0);
            if best.map_or(true, |v| fit > v.fit) {
                best = Some(GyroVerdict {
                    axis: i,
                    bias_rad_s: b,
                    fit,
                });
            }
        }
        best
    }
}

/// The works test of one surface from its sums (see the module doc): `n` the window's
/// weight, `ff` = Σ‖s‖², `beta` = ‖B_j‖², `fb` = Σ B_jᵀ s, `fbd` = Σ δ B_jᵀ s, `d` = Σ δ,
/// `dd` = Σ δ². Returns κ when the commands moved enough to measure it.
pub(super) fn incremental_slope(
    n: f64,
    ff: f64,
    beta: f64,
    fb: f64,
    fbd: f64,
    d: f64,
    dd: f64,
) -> Option<f64> {
    if !(n > 0.0 && beta > 0.0) {
        return None;
    }
    // Centered sums: Σ (δ − δ̄)² and Σ (δ − δ̄) B_jᵀ s.
    let sdd = dd - d * d / n;
    let sdf = fbd - d * fb / n;
    (beta * sdd >= EXCITATION_MIN * ff && sdd > 0.0).then(|| sdf / (beta * sdd))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Airframe;

    #[test]
    fn columns_are_the_jacobian_of_a_y_y() {
        let m = ControlModel::from_airframe(&Airframe::cao2019());
        let y = Vec3::new(0.3, -0.2, 0.1);
        let cols = bias_signature_columns(&m, &y);
        let f = |x: &Vec3| m.a(x) * x;
        for i in 0..3 {
            let h = 1e-6;
            let e = Vec3::ith(i, h);
            let num = -(f(&(y + e)) - f(&(y - e))) / (2.0 * h);
            assert!((num - cols.column(i)).norm() < 1e-6 * (1.0 + num.norm()));
        }
    }

    #[test]
    fn slope_needs_excitation() {
        // Constant command: no slope.
        assert!(incremental_slope(10.0, 1.0, 1.0, 1.0, 0.5, 5.0, 2.5).is_none());
    }
}
