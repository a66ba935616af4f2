//! Isolation and classification of surface faults from the lumped fault estimate.
//!
//! Inputs per step: the fault signature `s = f̂ − f̂_before` (rad/s², body FRD; f̂ low-passed,
//! minus its value frozen when the excursion began), the commanded deflections δ_cmd (rad),
//! `dt_s`. Construction: the effectiveness B (rad/s² per rad) and the surface limits (rad).
//! Output: [`Verdict`]: surface, class, magnitude and fit quality, or none.
//!
//! A fault of surface j makes the plant's moment differ from the model's by
//! `B_j (δ_actual,j − δ_cmd,j)`, so `s(k) ≈ b_j Δ_j(k)`, with, per class,
//!
//! ```text
//! stuck at c (and hard-over: c ≈ ±limit):  Δ_j = c − δ_cmd,j        (c fitted)
//! loss of effectiveness η:                  Δ_j = (η − 1) δ_cmd,j    (η fitted, regression
//!                                                                     through the origin)
//! float (no moment, position 0):            Δ_j = −δ_cmd,j           (= stuck at 0 = η 0)
//! ```
//!
//! Every hypothesis is fitted by least squares over an exponentially weighted window
//! (time constant `isolation_window_s`) on the full 3-vector, from sufficient statistics
//! (`Σ‖s‖², Σ b_jᵀs, Σ δ b_jᵀs, Σ δ, Σ δ²` per surface): no buffers, O(surfaces) per step.
//! The fit quality is the fraction of the signature's energy explained, `1 − res/Σ‖s‖²`.
//! The best surface must explain at least `isolation_fit`; otherwise the fault is not
//! attributable to one surface (`Element::Unknown`, `FaultClass::Additive`). Left and right
//! surfaces whose columns are mirror images (ailerons, elevators) are told apart by the
//! pitch component of b_j and by the commanded trajectory (antisymmetric in roll, symmetric
//! in pitch); under a pure roll command the two are indistinguishable (a physical limit).
//!
//! Model mismatch (the observer's airframe up to ±20 % off in inertia and coefficients) tilts
//! a surface fault's signature away from its model column, so that the best column may
//! explain less than `isolation_fit` of it, and the fault would go unisolated. A second,
//! lower bar therefore applies to a signature of *fixed direction*, which is what one
//! surface makes and what a moment rotating through the axes does not: the best surface is
//! also accepted when it explains at least
//! [`DIRECTIONAL_FIT_MIN`], the signature's scatter matrix Σ s sᵀ has at least
//! [`RANK1_MIN`] of its trace on its principal axis, and that axis is within
//! acos([`DIRECTION_COS_MIN`]) of the surface's column.
//!
//! Classification from the reconstructed position δ̂_j = δ_cmd,j + Δ̂_j: LOE is chosen when its
//! residual is below `loe_ratio` × the stuck fit's (a near-constant command fits both; stuck is
//! preferred) and its η̂ is not below −[`LOE_ETA_TOL`] (a surface moving against its command is
//! no loss of effectiveness: a command ramping beside a stuck surface, fitted through the
//! origin, gives η̂ ≪ 0); a stuck angle within `float_tol_rad` of 0, or η ≈ 0, is float; beyond
//! `hardover_frac` × limit it is hard-over.
//!
//! Gyro-bias hypotheses (one per gyro axis, [`gyro_bias`]): when the diagnoser passes the
//! signature columns of a gyro bias ([`Isolator::set_gyro_columns`], from
//! [`bias_signature_columns`]) and `isolation_gyro` is on, [`Isolator::gyro_verdict`] names a
//! gyro axis when it explains clearly more than the best surface *and* that surface still
//! works; [`Isolator::verdict`] stays the surface-only verdict.

mod gyro_bias;

pub use gyro_bias::{
    bias_signature_columns, GyroVerdict, EXCITATION_MIN, GYRO_RES_RATIO, WORKS_TOL,
};

use super::params::DiagnosisParams;
use super::FaultClass;
use crate::{Effectiveness, Mat3, SurfaceVec, Vec3, MAX_SURFACES};
use gyro_bias::GyroSums;
use nalgebra::Matrix3;

/// Fixed-direction bar: least fraction of the signature's energy the best surface explains.
pub const DIRECTIONAL_FIT_MIN: f64 = 0.5;
/// Fixed-direction bar: least share of the scatter matrix's trace on its principal axis
/// (1 = all samples along one line; a moment turning evenly through 3 axes gives ≈ 1/3).
pub const RANK1_MIN: f64 = 0.9;
/// Fixed-direction bar: least |cos| between the principal axis and the surface's column
/// (0.7 ≈ 45°): wide enough to admit the signatures that model mismatch tilts; a
/// fixed-direction fit below 0.8 means cos² < 0.8, i.e. an angle above 26°, so this bar is
/// what admits the tilted signatures at all.
pub const DIRECTION_COS_MIN: f64 = 0.7;

/// How far below 0 a fitted LOE gain may lie (model error) and still be an LOE; below it the
/// stuck hypothesis classifies (a ramping command fitted through the origin, not a loss).
pub const LOE_ETA_TOL: f64 = 0.2;

/// An isolation result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Verdict {
    pub surface: usize,
    pub class: FaultClass,
    /// η for LOE (0 for float), stuck angle (rad) for stuck/hard-over.
    pub magnitude: f64,
    /// Fraction of the signature's energy explained by the chosen hypothesis.
    pub fit: f64,
}

#[derive(Debug, Clone, Copy, Default)]
struct Sums {
    fb: f64,
    fbd: f64,
    d: f64,
    dd: f64,
}

/// Exponentially weighted least-squares isolator. No allocation.
#[derive(Debug, Clone)]
pub struct Isolator {
    n_surf: usize,
    b: Effectiveness,
    bb: [f64; MAX_SURFACES],
    limits_rad: [f64; MAX_SURFACES],
    window_s: f64,
    fit_min: f64,
    loe_ratio: f64,
    float_tol_rad: f64,
    hardover_frac: f64,
    n: f64,
    ff: f64,
    /// Exponentially weighted scatter matrix Σ s sᵀ.
    ss: Matrix3<f64>,
    sums: [Sums; MAX_SURFACES],
    /// Whether the gyro-bias hypotheses compete (`isolation_gyro`).
    gyro_on: bool,
    /// Signature columns of a gyro bias for the next sample (zero: no gyro evidence).
    gyro_cols: Mat3,
    gyro: GyroSums,
}

impl Isolator {
    pub fn new(
        b: &Effectiveness,
        n_surfaces: usize,
        limits_rad: &[f64],
        p: &DiagnosisParams,
    ) -> Self {
        let mut bb = [0.0; MAX_SURFACES];
        let mut lim = [f64::INFINITY; MAX_SURFACES];
        for j in 0..n_surfaces.min(MAX_SURFACES) {
            bb[j] = b.column(j).norm_squared();
            if let Some(&l) = limits_rad.get(j) {
                lim[j] = l;
            }
        }
        Self {
            n_surf: n_surfaces.min(MAX_SURFACES),
            b: *b,
            bb,
            limits_rad: lim,
            window_s: p.isolation_window_s,
            fit_min: p.isolation_fit,
            loe_ratio: p.loe_ratio,
            float_tol_rad: p.float_tol_rad,
            hardover_frac: p.hardover_frac,
            n: 0.0,
            ff: 0.0,
            ss: Matrix3::zeros(),
            sums: [Sums::default(); MAX_SURFACES],
            gyro_on: p.isolation_gyro,
            gyro_cols: Mat3::zeros(),
            gyro: GyroSums::default(),
        }
    }

    /// Replace the effectiveness columns (rad/s² per rad), e.g. when the model is scheduled
    /// at a new airspeed. The window's sums are kept: they mix the old and new scale only
    /// while the airspeed changes within one window (tens of ms to a few hundred ms).
    pub fn set_effectiveness(&mut self, b: &Effectiveness) {
        self.b = *b;
        for j in 0..self.n_surf {
            self.bb[j] = b.column(j).norm_squared();
        }
    }

    /// The signature columns of a gyro bias (rad/s² per rad/s, column i for gyro axis i, see
    /// [`bias_signature_columns`]) that the following [`Self::push`]es use; zero (the
    /// default) keeps the gyro hypotheses out.
    pub fn set_gyro_columns(&mut self, cols: &Mat3) {
        self.gyro_cols = *cols;
    }

    /// Start a new window.
    pub fn reset(&mut self) {
        self.n = 0.0;
        self.ff = 0.0;
        self.ss = Matrix3::zeros();
        self.sums = [Sums::default(); MAX_SURFACES];
        self.gyro = GyroSums::default();
    }

    /// Add one sample (`dt_s` > 0 weights it; the window forgets with `exp(−dt/T)`).
    pub fn push(&mut self, s: &Vec3, delta_cmd_rad: &SurfaceVec, dt_s: f64) {
        let w = (-dt_s / self.window_s).exp();
        self.n = self.n * w + 1.0;
        self.ff = self.ff * w + s.norm_squared();
        self.ss = self.ss * w + s * s.transpose();
        self.gyro.push(&self.gyro_cols, s, w);
        for j in 0..self.n_surf {
            let bs = self.b.column(j).dot(s);
            let d = delta_cmd_rad[j];
            let q = &mut self.sums[j];
            q.fb = q.fb * w + bs;
            q.fbd = q.fbd * w + d * bs;
            q.d = q.d * w + d;
            q.dd = q.dd * w + d * d;
        }
    }

    /// Fit residuals of surface j: (stuck residual, c), (LOE residual, η).
    fn fits(&self, j: usize) -> ((f64, f64), (f64, f64)) {
        let q = &self.sums[j];
        let beta = self.bb[j];
        let c = (q.fb / beta + q.d) / self.n;
        let res_stuck =
            self.ff - 2.0 * c * q.fb + 2.0 * q.fbd + beta * (c * c * self.n - 2.0 * c * q.d + q.dd);
        let (res_loe, eta) = if q.dd > 1e-12 * self.n {
            let kappa = q.fbd / (beta * q.dd);
            (
                self.ff - 2.0 * kappa * q.fbd + kappa * kappa * beta * q.dd,
                1.0 + kappa,
            )
        } else {
            (f64::INFINITY, f64::NAN)
        };
        ((res_stuck.max(0.0), c), (res_loe.max(0.0), eta))
    }

    /// The best-fitting surface hypothesis, whatever its fit (no data: `None`).
    fn best_surface(&self) -> Option<Verdict> {
        if self.n < 1.0 || self.ff <= 0.0 {
            return None;
        }
        let mut best: Option<Verdict> = None;
        for j in 0..self.n_surf {
            if self.bb[j] <= 0.0 {
                continue;
            }
            let ((rs, c), (rl, eta)) = self.fits(j);
            // A loss of effectiveness has 0 ≤ η ≤ 1 (up to the model's error): a fit with the
            // surface moving against its command (η̂ < 0) is no loss, whatever it explains.
            let (res, class, mag) = if rl < self.loe_ratio * rs && eta >= -LOE_ETA_TOL {
                if eta.abs() < self.float_tol_rad.max(0.1) {
                    (rl, FaultClass::Float, 0.0)
                } else {
                    (rl, FaultClass::LossOfEffectiveness, eta)
                }
            } else if c.abs() <= self.float_tol_rad {
                (rs, FaultClass::Float, 0.0)
            } else if c.abs() >= self.hardover_frac * self.limits_rad[j] {
                (rs, FaultClass::HardOver, c)
            } else {
                (rs, FaultClass::Stuck, c)
            };
            let fit = 1.0 - res / self.ff;
            if best.map_or(true, |b| fit > b.fit) {
                best = Some(Verdict {
                    surface: j,
                    class,
                    magnitude: mag,
                    fit,
                });
            }
        }
        best
    }

    /// The best single-surface explanation, if one explains at least `isolation_fit`.
    /// `None` means "not attributable to one surface" (or no data yet).
    pub fn verdict(&self) -> Option<Verdict> {
        let best = self.best_surface()?;
        if best.fit >= self.fit_min {
            return Some(best);
        }
        if best.fit < DIRECTIONAL_FIT_MIN {
            return None;
        }
        let (share, axis) = self.principal_axis()?;
        let col = self.b.column(best.surface);
        let cos = (col.dot(&axis) / col.norm()).abs();
        (share >= RANK1_MIN && cos >= DIRECTION_COS_MIN).then_some(best)
    }

    /// A gyro axis, when the gyro hypotheses are on and the decision rule of [`gyro_bias`]
    /// picks one over the best surface: the axis explains at least `isolation_fit`, leaves
    /// unexplained less than [`GYRO_RES_RATIO`] of what that surface leaves, and that surface
    /// still works (its
    /// incremental effectiveness, measurable under [`EXCITATION_MIN`], within [`WORKS_TOL`]
    /// of 1). `None` otherwise: the surface verdict stands.
    pub fn gyro_verdict(&self) -> Option<GyroVerdict> {
        if !self.gyro_on || self.n < 1.0 || self.ff <= 0.0 {
            return None;
        }
        let g = self.gyro.best(self.ff).filter(|g| g.fit >= self.fit_min)?;
        // The competitor is the surface verdict in force; without one (no surface passes
        // its bars) the gyro axis stands alone.
        let Some(v) = self.verdict() else {
            return Some(g);
        };
        let q = &self.sums[v.surface];
        let works = gyro_bias::incremental_slope(
            self.n,
            self.ff,
            self.bb[v.surface],
            q.fb,
            q.fbd,
            q.d,
            q.dd,
        )
        .is_some_and(|kappa| kappa.abs() <= WORKS_TOL);
        // Unexplained energies (fractions of Σ‖s‖²); the surface's must be measurable.
        let (res_g, res_s) = (1.0 - g.fit, 1.0 - v.fit);
        let clearly_more = res_s > 1e-9 && res_g < GYRO_RES_RATIO * res_s;
        (clearly_more && works).then_some(g)
    }

    /// Share of the scatter's trace on its principal axis, and that axis (unit).
    fn principal_axis(&self) -> Option<(f64, Vec3)> {
        let tr = self.ss.trace();
        if !(tr > 0.0 && tr.is_finite()) {
            return None;
        }
        let e = nalgebra::SymmetricEigen::new(self.ss);
        let i = e.eigenvalues.imax();
        Some((e.eigenvalues[i] / tr, e.eigenvectors.column(i).into_owned()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ControlModel;
    use crate::Airframe;

    fn setup() -> (Effectiveness, Isolator) {
        let m = ControlModel::from_airframe(&Airframe::cao2019());
        let b = *m.b();
        let iso = Isolator::new(&b, 5, &[0.4363; 5], &DiagnosisParams::default());
        (b, iso)
    }

    /// A commanded trajectory with roll and pitch content.
    fn cmd(t: f64) -> SurfaceVec {
        let roll = 0.08 * (3.0 * t).sin();
        let pitch = 0.05 * (2.1 * t).cos();
        let mut u = SurfaceVec::zeros();
        u[0] = -roll + 0.3 * pitch;
        u[1] = roll + 0.3 * pitch;
        u[2] = -0.5 * roll + pitch;
        u[3] = 0.5 * roll + pitch;
        u[4] = 0.04 * (1.3 * t).sin();
        u
    }

    /// Measured rates of the manoeuvre (rad/s).
    fn rates(t: f64) -> Vec3 {
        Vec3::new(0.4 * (3.0 * t).cos(), 0.1 * (2.1 * t).sin(), 0.05)
    }

    /// A surface fault on `surface` (actual position `actual(t, δ_cmd)`), with the gyro
    /// hypotheses competing; every surface verdict must leave the gyro out.
    fn run(surface: usize, actual: impl Fn(f64, f64) -> f64) -> Option<Verdict> {
        let (b, mut iso) = setup();
        let m = ControlModel::from_airframe(&Airframe::cao2019());
        let dt = 1e-3;
        for k in 0..300 {
            let t = k as f64 * dt;
            let u = cmd(t);
            let s: Vec3 = b.column(surface) * (actual(t, u[surface]) - u[surface]);
            iso.set_gyro_columns(&bias_signature_columns(&m, &rates(t)));
            iso.push(&s, &u, dt);
        }
        assert_eq!(iso.gyro_verdict(), None, "surface {surface}");
        iso.verdict()
    }

    /// A gyro bias `b` (rad/s) on `axis` under the manoeuvre: s = −J(y) e_axis b.
    fn gyro_run(
        axis: usize,
        b: f64,
        p: &DiagnosisParams,
    ) -> (Option<GyroVerdict>, Option<Verdict>) {
        let m = ControlModel::from_airframe(&Airframe::cao2019());
        let mut iso = Isolator::new(m.b(), 5, &[0.4363; 5], p);
        for k in 0..300 {
            let t = k as f64 * 1e-3;
            let cols = bias_signature_columns(&m, &rates(t));
            iso.set_gyro_columns(&cols);
            // Every surface's command moves within the window (the rudder's of `cmd` hardly
            // does in 0.3 s, and a surface whose command does not move keeps the verdict).
            let mut u = cmd(t);
            u[4] = 0.04 * (30.0 * t).sin();
            iso.push(&(cols.column(axis) * b), &u, 1e-3);
        }
        (iso.gyro_verdict(), iso.verdict())
    }

    #[test]
    fn a_constant_bias_signature_under_moving_commands_is_the_gyro() {
        for axis in 0..3 {
            let (g, _) = gyro_run(axis, 0.1, &DiagnosisParams::default());
            let g = g.unwrap_or_else(|| {
                panic!(
                    "axis {axis}: no gyro verdict, surface {:?}",
                    gyro_run(axis, 0.1, &DiagnosisParams::default()).1
                )
            });
            assert_eq!(g.axis, axis, "{g:?}");
            assert!((g.bias_rad_s - 0.1).abs() < 1e-9, "{g:?}");
            assert!(g.fit > 0.999, "{g:?}");
        }
    }

    #[test]
    fn the_gyro_hypotheses_can_be_switched_off() {
        let p = DiagnosisParams {
            isolation_gyro: false,
            ..Default::default()
        };
        assert_eq!(gyro_run(0, 0.1, &p).0, None);
    }

    #[test]
    fn a_stuck_aileron_is_the_aileron_not_the_gyro() {
        // Stuck near trim: its signature is mostly roll, like a roll-gyro bias's.
        let v = run(0, |_, _| 0.08).expect("isolated");
        assert_eq!((v.surface, v.class), (0, FaultClass::Stuck), "{v:?}");
    }

    #[test]
    fn without_command_motion_the_surface_keeps_the_verdict() {
        // A float of a surface held at a constant deflection looks like a constant moment:
        // nothing says the surface still works, so the gyro is not blamed.
        let (b, mut iso) = setup();
        let m = ControlModel::from_airframe(&Airframe::cao2019());
        let mut u = SurfaceVec::zeros();
        u[4] = 0.1;
        for _ in 0..300 {
            iso.set_gyro_columns(&bias_signature_columns(&m, &Vec3::zeros()));
            iso.push(&(b.column(4) * -0.1), &u, 1e-3);
        }
        assert_eq!(iso.gyro_verdict(), None);
        assert_eq!(iso.verdict().map(|v| v.surface), Some(4));
    }

    #[test]
    fn every_class_on_every_surface() {
        for j in 0..5 {
            let v = run(j, |_, _| 0.2).unwrap();
            assert_eq!((v.surface, v.class), (j, FaultClass::Stuck), "{v:?}");
            assert!((v.magnitude - 0.2).abs() < 1e-6);
            let v = run(j, |_, _| 0.43).unwrap();
            assert_eq!((v.surface, v.class), (j, FaultClass::HardOver), "{v:?}");
            let v = run(j, |_, _| 0.0).unwrap();
            assert_eq!((v.surface, v.class), (j, FaultClass::Float), "{v:?}");
            let v = run(j, |_, d| 0.5 * d).unwrap();
            assert_eq!(
                (v.surface, v.class),
                (j, FaultClass::LossOfEffectiveness),
                "{v:?}"
            );
            assert!((v.magnitude - 0.5).abs() < 1e-6);
        }
    }

    #[test]
    fn a_surface_moving_against_its_command_is_no_loss_of_effectiveness() {
        // δ_actual = −δ_cmd fits "LOE" exactly with η = −1; the stuck hypothesis classifies.
        let v = run(2, |_, d| -d).expect("isolated");
        assert_eq!(v.surface, 2, "{v:?}");
        assert_ne!(v.class, FaultClass::LossOfEffectiveness, "{v:?}");
        // Within the tolerance it is still an LOE (η̂ slightly below 0 is model error).
        let v = run(2, |_, d| -0.05 * d).expect("isolated");
        assert_eq!(v.class, FaultClass::Float, "η ≈ 0: {v:?}");
    }

    #[test]
    fn a_surface_seen_through_a_mismatched_model_is_isolated() {
        // The aircraft's rudder column is off the model's by 37°.
        let (b, mut iso) = setup();
        let j = 4;
        let col = b.column(j);
        // Tilt by 37° (cos 0.8): a component of 0.75 |b_j| perpendicular to b_j.
        let e = Vec3::new(0.0, 1.0, 0.0);
        let perp = (e - col * (col.dot(&e) / col.norm_squared())).normalize();
        let tilted = col.into_owned() + perp * (0.75 * col.norm());
        for k in 0..300 {
            let t = k as f64 * 1e-3;
            let d = cmd(t)[j];
            iso.push(&(tilted * (0.2 - d)), &cmd(t), 1e-3);
        }
        let v = iso.verdict().expect("isolated");
        assert_eq!(v.surface, j, "{v:?}");
        assert!(
            v.fit < DiagnosisParams::default().isolation_fit,
            "exercises the directional bar: {v:?}"
        );
    }

    #[test]
    fn an_additive_moment_is_not_a_surface() {
        let (_, mut iso) = setup();
        for k in 0..300 {
            let t = k as f64 * 1e-3;
            // A moment rotating through all axes fits no single column.
            let s = Vec3::new((5.0 * t).sin(), (5.0 * t).cos(), 0.7 * (3.0 * t).sin());
            iso.push(&s, &cmd(t), 1e-3);
        }
        assert!(iso.verdict().is_none());
    }
}
