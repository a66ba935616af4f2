//! In-flight self-calibration: a parameter Kalman filter that learns, in healthy flight, the
//! part of the lumped fault estimate f̂ that the model's own error explains, so that the
//! detector judges what is left against an allowance the data supports.
//!
//! Inputs per step: the low-passed f̂ (rad/s², body FRD), the measured rates y (rad/s), the
//! commanded deflections u (rad), `dt_s`, and whether learning is allowed (the caller's freeze,
//! [`SelfCal::gate`]; per sample: [`SelfCal::filter`], then the gate, then
//! [`SelfCal::update`]). Outputs: the learnt correction `Θ φ` (rad/s² per axis) and its 1-σ
//! band `sqrt(φᵀ P_i φ)` (rad/s² per axis), where
//!
//! ```text
//! φ = [p, q, r, u_0 … u_{n−1}, 1]   (low-passed with the detector's filter, gain a)
//! f̂_lp,i ≈ θ_iᵀ φ + e_i              (θ_i: the errors of row i of I⁻¹D, of B, and of Q)
//! ```
//!
//! Without a fault, f̂ ≈ ΔD y + ΔB u + ΔQ + (gyroscopic error, turbulence, noise): the first
//! three are linear in φ, so θ estimates the model's error in the damping, the control
//! columns (each column may turn: all three axes of every column are learnt) and the constant
//! moment. The gyroscopic error (quadratic in y) is not learnt; ρ_G stays on it.
//!
//! The estimator, per body axis i (independent filters sharing φ):
//! - Prior: θ_i = 0, P_i = diag(σ0²): from the airframe's identified 1-σ uncertainties where it
//!   has them (`crate::model::sigma`), else from the fixed allowance read as a uniform
//!   distribution, σ0 = ρ/√3 × the nominal term's size (ρ_A × the largest damping entry of
//!   row i for every rate; ρ_B × ‖column j of B‖ for surface j; σ for the constant).
//! - Exponential forgetting, λ = exp(−Δt / T_f) per update (T_f = `selfcal_forgetting_s`):
//!   θ_i is the weighted least-squares fit over a window of about T_f (the prior aside), so a
//!   change of f̂ is followed with a time constant of about T_f whatever R is. P_i is divided
//!   by λ only while every one of its variances is below its prior, and by no more than
//!   brings the closest one to it; time frozen ([`SelfCal::gate`]) is not forgetting time: a
//!   direction φ does not excite grows back to the prior and no further (no wind-up), and a parameter is learnt
//!   only in the directions φ excites (the gain is P φ / (φᵀ P φ + R)), so no separate
//!   excitation test is needed.
//! - Measurement noise R_i: the mean square of the innovation, learnt with the detector's
//!   `noise_tau_s`, starting at σ² (the disturbance bound), never below (0.01 σ)². Samples of f̂ are correlated
//!   (turbulence over ~1 s), so P is optimistic by about √(correlation time / update
//!   interval); the band's multiplier and the detector's learnt floor carry that.
//! - Updates at most every `selfcal_update_s` (the low-passed f̂ is correlated over its filter
//!   time; updating every sample would count the same information many times).
//!
//! Contracts: the caller freezes learning ([`SelfCal::gate`]) from the first raw excursion of
//! the detector on (SUSPECT), while a gyro excursion or a held gyro bias stands, and for
//! `recover_s` after; from a declared fault on, for the rest of the flight: a fault that is
//! detected is never learnt. A fault that stays
//! below the threshold is learnt at most at the pace of T_f (default 30 s, the floor's own
//! `noise_tau_s`, long against a detection time ≤ 3 s); after it the model has absorbed it (tested). The learnt state is kept
//! across [`SelfCal::reset_filter`] (it describes the vehicle). No allocation; fixed-size
//! matrices; deterministic.

use crate::model::ControlModel;
use crate::{SurfaceVec, Vec3, MAX_SURFACES};
use nalgebra::{SMatrix, SVector};

/// Number of regressors: 3 rates, up to `MAX_SURFACES` surfaces, 1 constant.
pub const N_REGRESSORS: usize = 3 + MAX_SURFACES + 1;
type Phi = SVector<f64, N_REGRESSORS>;
type Cov = SMatrix<f64, N_REGRESSORS, N_REGRESSORS>;

/// The learnt innovation variance R is kept ≥ (this × σ)²: with noise-free data R would go to
/// 0 and the covariance update lose its conditioning.
pub const R_FLOOR_FRACTION: f64 = 0.01;

/// The self-calibration's settings (from [`super::DiagnosisParams`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelfCalParams {
    /// Forgetting time T_f (s).
    pub forgetting_s: f64,
    /// Least interval between updates (s).
    pub update_s: f64,
    /// Time constant of the learnt innovation variance (s).
    pub noise_tau_s: f64,
    /// The disturbance bound σ (rad/s²): the initial innovation RMS and the constant's prior.
    pub sigma_rad_s2: f64,
    /// ρ_A, ρ_B: the fixed allowance the prior is drawn from (no identified σ).
    pub rho_a: f64,
    pub rho_b: f64,
    /// Whether the control columns are learnt too (else their prior is 0: not learnt).
    pub learn_control: bool,
}

/// One parameter Kalman filter per body axis. `Clone`, no allocation.
#[derive(Debug, Clone)]
pub struct SelfCal {
    p: SelfCalParams,
    n_surfaces: usize,
    theta: [Phi; 3],
    cov: [Cov; 3],
    /// Prior variances per axis (the cap of each diagonal entry).
    prior: [Phi; 3],
    /// Learnt mean square of the innovation per axis ((rad/s²)²).
    innov_ms: Vec3,
    /// Low-passed regressors; None until primed.
    phi_lp: Option<Phi>,
    /// Time since the last update (s).
    since_update_s: f64,
    /// Number of updates taken (for reports and tests).
    updates: u64,
    /// Whether the next sample may be learnt from ([`SelfCal::gate`]).
    learn: bool,
    /// Time left (s) before learning resumes after the last excursion.
    hold_s: f64,
    /// A fault has been declared since the last reset: nothing more is learnt this flight.
    latched: bool,
}

impl SelfCal {
    /// A filter at its prior for `model` (scheduled at its reference condition).
    pub fn new(model: &ControlModel, p: SelfCalParams) -> Self {
        let n = model.n_surfaces().min(MAX_SURFACES);
        let third = 1.0 / 3f64.sqrt();
        let mut prior = [Phi::zeros(); 3];
        let ident = model.term_sigma();
        // I⁻¹ D by columns (the damping term of each unit rate).
        let d = crate::Mat3::from_columns(&[
            model.damping_term(&Vec3::x()),
            model.damping_term(&Vec3::y()),
            model.damping_term(&Vec3::z()),
        ]);
        for (i, pr) in prior.iter_mut().enumerate() {
            let d_row = d.row(i).abs().max();
            for k in 0..3 {
                pr[k] = match ident {
                    Some(s) if s.damping[(i, k)] > 0.0 => s.damping[(i, k)],
                    _ => p.rho_a * third * d_row,
                };
            }
            for j in (0..n).filter(|_| p.learn_control) {
                pr[3 + j] = match ident {
                    Some(s) if s.b[(i, j)] > 0.0 => s.b[(i, j)],
                    _ => p.rho_b * third * model.b().column(j).norm(),
                };
            }
            pr[N_REGRESSORS - 1] = match ident {
                Some(s) if s.constant[i] > 0.0 => s.constant[i],
                _ => p.sigma_rad_s2,
            };
            *pr = pr.map(|v| v * v);
        }
        let cov = [0, 1, 2].map(|i| Cov::from_diagonal(&prior[i]));
        Self {
            p,
            n_surfaces: n,
            theta: [Phi::zeros(); 3],
            cov,
            prior,
            innov_ms: Vec3::repeat(p.sigma_rad_s2 * p.sigma_rad_s2),
            phi_lp: None,
            since_update_s: 0.0,
            updates: 0,
            learn: false,
            hold_s: 0.0,
            latched: false,
        }
    }

    /// Forget the regressor filter (after a diagnoser reset); the learnt model is kept.
    pub fn reset_filter(&mut self) {
        self.phi_lp = None;
        self.since_update_s = 0.0;
        self.learn = false;
        self.hold_s = 0.0;
        self.latched = false;
    }

    /// The freeze: the next sample is learnt from only when `armed` and either `calibrating`
    /// (a flight-phase settle, whose excursions are not judged) or `quiet` (no excursion or
    /// detection of the residual, i.e. SUSPECT on; no gyro excursion; no held gyro bias) and
    /// quiet for `recover_s` since it last was not. Once a fault is `declared` (outside a
    /// calibration) nothing more is learnt until [`SelfCal::reset_filter`] (the diagnoser's
    /// reset: the flight's end): a stuck surface's signature vanishes whenever the command
    /// passes the stuck angle, and the damaged aircraft must not become the nominal model.
    pub fn gate(
        &mut self,
        armed: bool,
        calibrating: bool,
        quiet: bool,
        declared: bool,
        recover_s: f64,
        dt_s: f64,
    ) {
        self.latched |= declared && !calibrating;
        self.hold_s = if quiet {
            (self.hold_s - dt_s).max(0.0)
        } else {
            recover_s
        };
        self.learn = armed && !self.latched && (calibrating || (quiet && self.hold_s <= 0.0));
    }

    fn regressors(&self, y: &Vec3, u: &SurfaceVec) -> Phi {
        let mut phi = Phi::zeros();
        phi.fixed_rows_mut::<3>(0).copy_from(y);
        for j in 0..self.n_surfaces {
            phi[3 + j] = u[j];
        }
        phi[N_REGRESSORS - 1] = 1.0;
        phi
    }

    /// One sample's regressors: low-pass φ with gain `a` (the detector's filter). Call before
    /// [`SelfCal::correction`] and [`SelfCal::band`] of the sample.
    pub fn filter(&mut self, y: &Vec3, u: &SurfaceVec, a: f64) {
        let phi_now = self.regressors(y, u);
        match &mut self.phi_lp {
            Some(v) => *v += (phi_now - *v) * a,
            None => self.phi_lp = Some(phi_now),
        }
    }

    /// Learn from the sample's low-passed f̂ `f_lp` when the gate set by [`SelfCal::gate`]
    /// for this very sample allows it and the update interval has passed. Call after the gate,
    /// so the first sample of an excursion is not learnt. While learning is frozen the
    /// interval restarts: a freeze never inflates the covariance (forgetting covers only time
    /// in which the filter was learning). A non-finite innovation is skipped.
    pub fn update(&mut self, f_lp: &Vec3, dt_s: f64) {
        let Some(phi) = self.phi_lp else {
            return;
        };
        if !self.learn {
            self.since_update_s = 0.0;
            return;
        }
        self.since_update_s += dt_s.max(0.0);
        if self.since_update_s < self.p.update_s {
            return;
        }
        let gap = self.since_update_s;
        self.since_update_s = 0.0;
        let inv_lambda = (gap / self.p.forgetting_s).exp();
        let a_noise = 1.0 - (-gap / self.p.noise_tau_s).exp();
        let r_floor = (R_FLOOR_FRACTION * self.p.sigma_rad_s2).powi(2);
        for i in 0..3 {
            let innov = f_lp[i] - self.theta[i].dot(&phi);
            if !innov.is_finite() {
                continue;
            }
            let cov = &mut self.cov[i];
            let pphi = *cov * phi;
            let s = phi.dot(&pphi) + self.innov_ms[i];
            if s > 0.0 && s.is_finite() {
                let gain = pphi / s;
                self.theta[i] += gain * innov;
                *cov -= gain * pphi.transpose();
                // Forget (divide by λ) only while every variance is below its prior, and by no
                // more than brings the closest one to it: an unexcited direction grows back to
                // the prior and no further (no wind-up).
                // A variance at or above its prior gives a ratio ≤ 1, so no forgetting at all.
                let prior = &self.prior[i];
                let scale = (0..N_REGRESSORS)
                    .filter(|&k| prior[k] > 0.0)
                    .map(|k| prior[k] / cov[(k, k)].max(f64::MIN_POSITIVE))
                    .fold(inv_lambda, f64::min)
                    .max(1.0);
                // Symmetric against rounding.
                let sym = (*cov + cov.transpose()) * (0.5 * scale);
                *cov = sym;
            }
            self.innov_ms[i] += (innov * innov - self.innov_ms[i]) * a_noise;
            self.innov_ms[i] = self.innov_ms[i].max(r_floor);
        }
        self.updates += 1;
    }

    /// The learnt correction `Θ φ_lp` (rad/s² per axis); zero before the first sample.
    pub fn correction(&self) -> Vec3 {
        match &self.phi_lp {
            Some(phi) => Vec3::from_fn(|i, _| self.theta[i].dot(phi)),
            None => Vec3::zeros(),
        }
    }

    /// The 1-σ band of the correction at the present regressors, `sqrt(φᵀ P_i φ)` (rad/s²).
    pub fn band(&self) -> Vec3 {
        match &self.phi_lp {
            Some(phi) => Vec3::from_fn(|i, _| phi.dot(&(self.cov[i] * phi)).max(0.0).sqrt()),
            None => Vec3::zeros(),
        }
    }

    /// The learnt error of the control term: ΔB (rad/s² per rad), column j for surface j.
    pub fn control_error(&self) -> crate::Effectiveness {
        let mut b = crate::Effectiveness::zeros();
        for i in 0..3 {
            for j in 0..self.n_surfaces {
                b[(i, j)] = self.theta[i][3 + j];
            }
        }
        b
    }

    /// The learnt error of the damping I⁻¹D (1/s).
    pub fn damping_error(&self) -> crate::Mat3 {
        crate::Mat3::from_fn(|i, k| self.theta[i][k])
    }

    /// How many updates have been taken.
    pub fn updates(&self) -> u64 {
        self.updates
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Airframe;
    use rand::{Rng, SeedableRng};

    fn params() -> SelfCalParams {
        SelfCalParams {
            forgetting_s: 30.0,
            update_s: 0.02,
            noise_tau_s: 30.0,
            sigma_rad_s2: 0.2,
            rho_a: 0.2,
            rho_b: 0.2,
            learn_control: true,
        }
    }

    /// A plant whose B is the model's with column 0 turned and 15 % short, and damping 10 %
    /// stronger, flown with rich excitation: f̂ = the model's error + noise. The filter learns
    /// the errors and its band shrinks well below the prior's.
    fn fly(cal: &mut SelfCal, m: &ControlModel, secs: f64, scale: f64, learn: bool) {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let dt = 0.004;
        let mut db = crate::Effectiveness::zeros();
        let c0 = m.b().column(0).into_owned();
        db.set_column(0, &(c0 * -0.15 + Vec3::new(0.0, 0.1, 0.05) * c0.norm()));
        for k in 0..(secs / dt) as usize {
            let t = k as f64 * dt;
            let y = Vec3::new(
                (1.3 * t).sin(),
                0.4 * (0.7 * t).cos(),
                0.2 * (2.1 * t).sin(),
            );
            let mut u = SurfaceVec::zeros();
            for j in 0..m.n_surfaces() {
                u[j] = 0.1 * ((0.9 + 0.37 * j as f64) * t + j as f64).sin();
            }
            let f = (m.damping_term(&y) * 0.1 + db * u) * scale
                + Vec3::from_fn(|_, _| 0.02 * (rng.gen::<f64>() - 0.5));
            cal.filter(&y, &u, 1.0);
            cal.gate(true, false, learn, false, 0.0, dt);
            cal.update(&f, dt);
        }
    }

    #[test]
    fn it_learns_a_turned_control_column_and_its_band_shrinks() {
        let m = ControlModel::from_airframe(&Airframe::cao2019());
        let mut cal = SelfCal::new(&m, params());
        fly(&mut cal, &m, 1.0, 1.0, true);
        let band_early = cal.band();
        fly(&mut cal, &m, 240.0, 1.0, true);
        let c0 = m.b().column(0).into_owned();
        let want = c0 * -0.15 + Vec3::new(0.0, 0.1, 0.05) * c0.norm();
        let got = cal.control_error().column(0).into_owned();
        assert!((got - want).norm() < 0.05 * c0.norm(), "{got} vs {want}");
        let dd = cal.damping_error();
        let d00 = m.damping_term(&Vec3::x())[0];
        assert!((dd[(0, 0)] - 0.1 * d00).abs() < 0.05 * d00.abs(), "{dd}");
        let band = cal.band();
        assert!(
            band.max() < 0.3 * band_early.max(),
            "{band} vs {band_early}"
        );
    }

    #[test]
    fn frozen_it_learns_nothing_and_without_excitation_it_forgets_to_the_prior_not_beyond() {
        let m = ControlModel::from_airframe(&Airframe::cao2019());
        let mut cal = SelfCal::new(&m, params());
        let prior = cal.cov[0];
        fly(&mut cal, &m, 30.0, 1.0, true);
        let (theta, n) = (cal.theta, cal.updates());
        // Frozen: a large "fault" in f̂ changes nothing learnt.
        fly(&mut cal, &m, 10.0, 20.0, false);
        assert_eq!(cal.theta, theta);
        assert_eq!(cal.updates(), n);
        // Unexcited (φ = constant only) for 40 T_f: the rate and surface variances grow back
        // until one reaches its prior, and none goes beyond it.
        let (y, u) = (Vec3::zeros(), SurfaceVec::zeros());
        cal.gate(true, false, true, false, 0.0, 0.02);
        for _ in 0..(1200.0 / 0.02) as usize {
            cal.filter(&y, &u, 1.0);
            cal.update(&Vec3::zeros(), 0.02);
        }
        let mut most = 0f64;
        for k in 0..N_REGRESSORS - 1 {
            let (v, p0) = (cal.cov[0][(k, k)], prior[(k, k)]);
            if p0 > 0.0 {
                assert!(v <= p0 * (1.0 + 1e-9), "{k}: {v} vs {p0}");
                most = most.max(v / p0);
            }
        }
        assert!(most > 0.99, "wound back to the prior: {most}");
    }

    /// The forgetting time is long against a detection: a roll fault of 0.5 rad/s², not
    /// frozen, is learnt only at that pace. After 3 s (the latest detection the arena scores,
    /// a tenth of T_f) the window holds 1 − e^(−0.1) ≈ 10 % of it; the bound allows for
    /// leakage into the rate and surface regressors (over so short a stretch the correction
    /// may lean either way). R is tiny here (0.006 rad/s² noise): that does not speed it up.
    #[test]
    fn an_unfrozen_fault_is_learnt_at_the_forgetting_pace() {
        let m = ControlModel::from_airframe(&Airframe::cao2019());
        let mut cal = SelfCal::new(&m, params());
        fly(&mut cal, &m, 60.0, 0.0, true);
        let step = Vec3::new(0.5, 0.0, 0.0);
        let dt = 0.004;
        for k in 0..(3.0 / dt) as usize {
            let t = k as f64 * dt;
            let y = Vec3::new((1.3 * t).sin(), 0.4 * (0.7 * t).cos(), 0.0);
            let mut u = SurfaceVec::zeros();
            u[0] = 0.1 * (0.9 * t).sin();
            cal.filter(&y, &u, 1.0);
            cal.update(&step, dt);
        }
        let c = cal.correction();
        assert!(c[0].abs() < 0.15 * 0.5, "{c}");
    }

    /// A freeze of 10 T_f, then learning again: the first update after it forgets no more than
    /// one update interval's worth (the freeze is not counted as forgetting time), so no
    /// variance jumps above its prior and what was learnt is kept.
    #[test]
    fn a_long_freeze_does_not_inflate_the_covariance() {
        let m = ControlModel::from_airframe(&Airframe::cao2019());
        let mut cal = SelfCal::new(&m, params());
        let prior = cal.prior;
        fly(&mut cal, &m, 30.0, 1.0, true);
        let before = cal.cov;
        fly(&mut cal, &m, 300.0, 1.0, false);
        assert_eq!(cal.cov, before);
        fly(&mut cal, &m, 0.1, 1.0, true);
        for i in 0..3 {
            for k in 0..N_REGRESSORS {
                let (v, v0, p0) = (cal.cov[i][(k, k)], before[i][(k, k)], prior[i][k]);
                assert!(
                    v <= p0 * (1.0 + 1e-9),
                    "axis {i} term {k}: {v} above prior {p0}"
                );
                // One interval's forgetting is exp(0.02 / 30) − 1 ≈ 0.07 %; 0.1 s of learning
                // only shrinks the rest.
                assert!(
                    v <= v0 * 1.01 + 1e-300,
                    "axis {i} term {k}: {v} vs {v0} before"
                );
            }
        }
    }

    /// A non-finite f̂ (a NaN from a bad sample) is skipped: nothing learnt turns NaN.
    #[test]
    fn a_non_finite_sample_is_skipped() {
        let m = ControlModel::from_airframe(&Airframe::cao2019());
        let mut cal = SelfCal::new(&m, params());
        fly(&mut cal, &m, 5.0, 1.0, true);
        let n = cal.updates();
        let (y, u) = (Vec3::new(0.1, 0.0, 0.0), SurfaceVec::zeros());
        for _ in 0..10 {
            cal.filter(&y, &u, 1.0);
            cal.update(&Vec3::new(f64::NAN, f64::INFINITY, 0.0), 0.02);
        }
        assert!(cal.updates() > n);
        assert!(cal.theta.iter().all(|t| t.iter().all(|v| v.is_finite())));
        assert!(cal.correction().iter().all(|v| v.is_finite()));
        assert!(cal.innov_ms.iter().all(|v| v.is_finite()));
    }
}
