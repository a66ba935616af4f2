//! Detection: structured residual of the lumped fault estimate with an adaptive
//! model-uncertainty threshold, debounced (threshold + hold time, hysteresis on release).
//!
//! Inputs per step (body FRD): the low-passed fault estimate f̂ (rad/s²), the model terms
//! (rad/s², low-passed with the same filter so that the comparison is consistent): the
//! rate-damping part `D(y) = I⁻¹ D y` and the gyroscopic part `G(y) = −I⁻¹ (y × I y)` of
//! `A(y) y`, and `B u`; the observer error e_m = x̂ − y (rad/s) and `dt_s`.
//! Output: [`ResidualOut`]: residual (rad/s²), the adaptive threshold on ‖f̂‖ (rad/s²), the raw
//! and the debounced decision.
//!
//! Without a fault, f̂ ≈ r + ΔD(y) + ΔG(y) + ΔB u with ‖r‖ ≤ σ and relative model errors
//! bounded by ρ_A (damping), ρ_G (gyroscopic) and ρ_B (control). The two parts of A(y) y get
//! their own bounds because their errors are not proportional: an error common to the whole
//! inertia scales the damping part and leaves the gyroscopic part exact, so one factor on
//! A(y) y would both miss the real error's direction and allow one that cannot occur. The
//! residual is the distance from f̂ to the set of estimates that model error alone can
//! produce:
//!
//! ```text
//! res = min_{|a| ≤ ρ_A, |g| ≤ ρ_G, |c| ≤ ρ_B} ‖f̂ − a·D(y) − g·G(y) − c·B u‖,
//! fault ⇔ res > σ + margin
//! ```
//!
//! (the distance to a zonotope, solved exactly: 0 inside, else the best of its six faces, each
//! a box-constrained least-squares problem in two variables). This is tighter than the
//! triangle bound `‖f̂‖ > σ + margin + ρ_A‖D‖ + ρ_G‖G‖ + ρ_B‖B u‖` for faults that do not line
//! up with the model terms, and never looser. The reported threshold on ‖f̂‖ is
//! `‖f̂‖ − res + σ + margin`.
//!
//! Noise-adaptive floor (`noise_adapt`): each axis's nominal scatter s_i of f̂_lp is learnt
//! online, `m_i ← m_i + a (min(|f_i|, c σ_i)² − m_i)`, `w ← w + a (1 − w)`, `s_i² = m_i / w`,
//! `a = 1 − exp(−dt/τ)`, c = `noise_clip` (w removes the start's bias towards 0: until τ has
//! passed s_i is the plain RMS of the samples so far); outside a calibration the s_i in force
//! rises at most by `noise_rise_per_s` per second (from σ/k up), falls at once,
//! skipped while a detection stands unless calibrating ([`ResidualDetector::set_calibrating`]:
//! a flight-phase gate's settling, whose output is discarded; its end restarts the debounce)
//! (a declared fault is never learnt; an undeclared one is
//! learnt at most with the weight of τ = `noise_tau_s`). It is kept across [`reset`]: it
//! describes the flight's conditions, not the estimator's state. Each axis's floor is
//! `σ_i = max(σ, noise_k s_i) + margin`; the test scales axis i by 1/σ_i and compares the
//! zonotope distance there with 1 (with equal σ_i this is exactly the test above).
//!
//! The ball test's radius scales with the largest floor's growth over σ + margin (r0 = κσ is
//! proportional to the disturbance bound).
//!
//! The allowance widens σ_i by `|(B u)_i − (B u)_slow,i| + k_σ band_i` (see
//! [`super::params`]): the real surface may trail the model's by one further lag, and the
//! airframe's identified 1-σ uncertainties give a band on the prediction at the present rates
//! and deflections (`ModelTerms::uncertainty`, `crate::model::sigma`; zero for an airframe
//! without them), of which `model_sigma_k` are allowed. While f̂ is out of the set without the
//! allowance, the lag part can only shrink and the band's part is capped at its value when f̂
//! left the set, so a command that reacts to a fault (the autopilot's loop, the FTC's
//! compensation) never raises the floor the fault is judged by.
//!
//! A second, independent test uses seed 000's ball: ‖e_m‖ > ball_factor · κσ + ball_noise
//! (the noise term because κσ bounds the disturbance's share of e_m, not the gyro noise).

use super::debounce::{held_for, latch};
use super::params::{DiagnosisParams, TIME_EPS_S};
use super::scatter::{Average, LearntScale};
use crate::{Mat3, Vec3};

/// Seed 000's ultimate bound on the observer error: `r0 = κ σ`, `κ = 2 λmax(P) / λmin(Qₗ)`
/// (rad/s for σ in rad/s²·s… as in the paper: ‖e_m‖ ≤ r0).
pub fn ball_radius(p: &Mat3, q_l: &Mat3, sigma_rad_s2: f64) -> f64 {
    let ep = p.symmetric_eigenvalues();
    let eq = q_l.symmetric_eigenvalues();
    let lmax = ep.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let lmin = eq.iter().cloned().fold(f64::INFINITY, f64::min);
    if lmin > 0.0 {
        2.0 * lmax / lmin * sigma_rad_s2
    } else {
        f64::INFINITY
    }
}

/// Distance from `f` to `{a g + c h : |a| ≤ ra, |c| ≤ rb}` (exact).
pub fn box_distance(f: &Vec3, g: &Vec3, h: &Vec3, ra: f64, rb: f64) -> f64 {
    let gg = g.dot(g);
    let hh = h.dot(h);
    let gh = g.dot(h);
    let fg = f.dot(g);
    let fh = f.dot(h);
    let dist = |a: f64, c: f64| (f - g * a - h * c).norm();
    // Interior (unconstrained) solution, when the 2×2 normal equations are regular.
    let det = gg * hh - gh * gh;
    if det > 1e-12 * (gg * hh).max(1e-300) {
        let a = (fg * hh - fh * gh) / det;
        let c = (fh * gg - fg * gh) / det;
        if a.abs() <= ra && c.abs() <= rb {
            return dist(a, c);
        }
    }
    // On an edge one coefficient is at its bound; the other is the clamped least-squares
    // value given it (`proj` = f·its vector, `sq` = its vector's square, `r` = its bound).
    let other = |fixed: f64, proj: f64, sq: f64, r: f64| {
        if sq > 0.0 {
            ((proj - fixed * gh) / sq).clamp(-r, r)
        } else {
            0.0
        }
    };
    let mut best = f64::INFINITY;
    for a in [-ra, ra] {
        best = best.min(dist(a, other(a, fh, hh, rb)));
    }
    for c in [-rb, rb] {
        best = best.min(dist(other(c, fg, gg, ra), c));
    }
    best
}

/// Distance from `f` to the zonotope `{a g + b h + c k : |a| ≤ ra, |b| ≤ rb, |c| ≤ rc}`
/// (exact). Inside (a regular 3×3 solve within the box) it is 0; otherwise the closest point
/// has at least one coefficient at its bound (on the boundary of a full zonotope; for a flat
/// one, any point can be moved along the null space until a coefficient reaches its bound),
/// so it is the best of the six faces, each a [`box_distance`].
pub fn zonotope_distance(f: &Vec3, g: &Vec3, h: &Vec3, k: &Vec3, ra: f64, rb: f64, rc: f64) -> f64 {
    if rc == 0.0 || k.norm_squared() == 0.0 {
        return box_distance(f, g, h, ra, rb);
    }
    let m = Mat3::from_columns(&[*g, *h, *k]);
    let scale = g.norm() * h.norm() * k.norm();
    if m.determinant().abs() > 1e-12 * scale.max(1e-300) {
        if let Some(inv) = m.try_inverse() {
            let c = inv * f;
            if c[0].abs() <= ra && c[1].abs() <= rb && c[2].abs() <= rc {
                return 0.0;
            }
        }
    }
    let mut best = f64::INFINITY;
    for s in [-1.0, 1.0] {
        best = best.min(box_distance(&(f - g * (s * ra)), h, k, rb, rc));
        best = best.min(box_distance(&(f - h * (s * rb)), g, k, ra, rc));
        best = best.min(box_distance(&(f - k * (s * rc)), g, h, ra, rb));
    }
    best
}

/// The model terms that the model-uncertainty set is built on (rad/s², body FRD).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ModelTerms {
    /// Rate-damping part of A(y) y: `I⁻¹ D y`.
    pub damping: Vec3,
    /// Gyroscopic part of A(y) y: `−I⁻¹ (y × I y)`.
    pub gyroscopic: Vec3,
    /// Control term `B u`.
    pub control: Vec3,
    /// The 1-σ band of the model's prediction from the airframe's identified uncertainties
    /// (`ControlModel::uncertainty_band`; zero without them).
    pub uncertainty: Vec3,
}

impl ModelTerms {
    /// Model terms of `model` at rates `y` (rad/s) and deflections `u` (rad).
    pub fn of(model: &crate::model::ControlModel, y: &Vec3, u: &crate::SurfaceVec) -> Self {
        Self {
            damping: model.damping_term(y),
            gyroscopic: model.gyroscopic_term(y),
            control: model.b() * u,
            uncertainty: model.uncertainty_band(y, u),
        }
    }

    /// First-order low-pass towards `x` with gain `a` ∈ (0, 1].
    pub fn follow(&mut self, x: &Self, a: f64) {
        self.damping += (x.damping - self.damping) * a;
        self.gyroscopic += (x.gyroscopic - self.gyroscopic) * a;
        self.control += (x.control - self.control) * a;
        self.uncertainty += (x.uncertainty - self.uncertainty) * a;
    }
}

/// One step's detection result.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ResidualOut {
    /// Distance of f̂ from what model error can explain (rad/s²).
    pub residual_rad_s2: f64,
    /// ‖f̂_lp‖ (rad/s²).
    pub f_norm_rad_s2: f64,
    /// Adaptive threshold on ‖f̂_lp‖ (rad/s²).
    pub threshold_rad_s2: f64,
    /// Above the threshold at this step (before debounce), either test.
    pub above: bool,
    /// Debounced decision.
    pub detected: bool,
    /// How long the current excursion has lasted (s).
    pub above_for_s: f64,
}

/// Debounced residual test. No allocation.
#[derive(Debug, Clone)]
pub struct ResidualDetector {
    sigma_rad_s2: f64,
    margin_rad_s2: f64,
    adapt: bool,
    noise_tau_s: f64,
    noise_k: f64,
    noise_clip: f64,
    noise_rise_per_s: f64,
    /// The learnt RMS of f̂_lp per axis (rad/s²), see [`super::scatter`].
    noise: LearntScale,
    /// Learning regardless of the detection, see [`ResidualDetector::set_calibrating`].
    calibrating: bool,
    /// Current per-axis floor σ_i (rad/s²), without the servo-lag allowance.
    floor_axis: Vec3,
    /// Time constant of the servo-lag allowance (s); 0 = off.
    servo_lag_s: f64,
    /// The control term through that further lag (rad/s²); None after a reset.
    control_slow: Option<Vec3>,
    /// The servo-lag allowance in force (rad/s² per axis).
    servo_allow: Vec3,
    /// `model_sigma_k`: how many 1-σ of the identified uncertainty the floor allows.
    sigma_k: f64,
    /// The identified-uncertainty allowance when f̂ last left the set (its cap while out);
    /// None while inside, and after a reset.
    band_cap: Option<Vec3>,
    rho_a: f64,
    rho_g: f64,
    rho_b: f64,
    floor_rad_s2: f64,
    ball_rad_s: f64,
    hold_s: f64,
    strong_ratio: f64,
    strong_hold_s: f64,
    clear_s: f64,
    exit_ratio: f64,
    above_s: f64,
    strong_s: f64,
    below_s: f64,
    detected: bool,
}

impl ResidualDetector {
    /// `ball_rad_s` is the ‖e_m‖ limit (ball_factor · r0 + ball_noise; ∞ disables it; so does
    /// ball_factor = 0).
    pub fn new(p: &DiagnosisParams, ball_rad_s: f64) -> Self {
        let floor = p.sigma_rad_s2 + p.margin_rad_s2;
        Self {
            sigma_rad_s2: p.sigma_rad_s2,
            margin_rad_s2: p.margin_rad_s2,
            adapt: p.noise_adapt,
            noise_tau_s: p.noise_tau_s,
            noise_k: p.noise_k,
            noise_clip: p.noise_clip,
            noise_rise_per_s: p.noise_rise_per_s,
            noise: LearntScale::new(Average::Rms),
            calibrating: false,
            servo_lag_s: p.servo_lag_uncertainty_s,
            control_slow: None,
            servo_allow: Vec3::zeros(),
            sigma_k: p.model_sigma_k,
            band_cap: None,
            floor_axis: Vec3::repeat(floor),
            rho_a: p.rel_error_a,
            rho_g: p.rel_error_gyro,
            rho_b: p.rel_error_b,
            floor_rad_s2: p.sigma_rad_s2 + p.margin_rad_s2,
            ball_rad_s: if p.ball_factor > 0.0 {
                ball_rad_s
            } else {
                f64::INFINITY
            },
            hold_s: p.hold_s,
            strong_ratio: p.strong_ratio,
            strong_hold_s: p.strong_hold_s,
            clear_s: p.clear_s,
            exit_ratio: p.exit_ratio,
            above_s: 0.0,
            strong_s: 0.0,
            below_s: 0.0,
            detected: false,
        }
    }

    pub fn reset(&mut self) {
        self.control_slow = None;
        self.servo_allow = Vec3::zeros();
        self.band_cap = None;
        self.above_s = 0.0;
        self.strong_s = 0.0;
        self.below_s = 0.0;
        self.detected = false;
    }

    /// σ + margin (rad/s²): the floor without the learnt scatter.
    pub fn floor_rad_s2(&self) -> f64 {
        self.floor_rad_s2
    }

    /// The current per-axis floor σ_i (rad/s², body FRD).
    pub fn floor_axis_rad_s2(&self) -> Vec3 {
        self.floor_axis
    }

    /// The learnt nominal RMS of f̂_lp per axis (rad/s²).
    pub fn noise_rms_rad_s2(&self) -> Vec3 {
        self.noise.in_force()
    }

    /// While calibrating the scatter is learnt whatever the detection says; at its end the
    /// debounce restarts (the learnt scatter kept). Returns true at that end.
    pub fn set_calibrating(&mut self, on: bool) -> bool {
        let ended = self.calibrating && !on;
        self.calibrating = on;
        if ended {
            self.reset();
        }
        ended
    }

    /// Learn the scatter from `f` (skipped while a detection stands, unless calibrating) and
    /// update the floors.
    fn learn(&mut self, f: &Vec3, dt_s: f64) {
        if !self.adapt {
            return;
        }
        if (self.calibrating || !self.detected) && dt_s > 0.0 {
            let a = 1.0 - (-dt_s / self.noise_tau_s).exp();
            let clip = self.floor_axis * self.noise_clip;
            let v = f.zip_map(&clip, |x, c| x.abs().min(c));
            self.noise.add(&v, a);
        }
        // The average's RMS; in force at once while calibrating, else rising at most by
        // noise_rise_per_s per second from at least σ / k (where it starts to matter).
        let base = self.sigma_rad_s2 / self.noise_k;
        let rise = self.noise_rise_per_s.powf(dt_s.max(0.0));
        let rms = self.noise.update(self.calibrating, base, rise);
        for i in 0..3 {
            self.floor_axis[i] = self.sigma_rad_s2.max(self.noise_k * rms[i]) + self.margin_rad_s2;
        }
    }

    /// The allowance per axis (rad/s²): how far B u has moved from its further-lagged copy,
    /// plus `sigma_k` × the identified 1-σ band. While f̂ is out of the set without the
    /// allowance (`out`), the lag part may
    /// only shrink: a command that moves with or after f̂ (the autopilot's or the FTC's
    /// reaction to a fault) must not widen the floor the fault is judged by; a command step
    /// that came first (a mode change) carries its allowance through the transient it causes.
    /// The band's part is capped, while out, at its value when f̂ left the set (a reaction
    /// does not widen it; a dip of the rates or deflections does not ratchet it down).
    fn servo_allowance(&mut self, terms: &ModelTerms, out: bool, dt_s: f64) -> Vec3 {
        let slow = self.control_slow.get_or_insert(terms.control);
        let fresh = (terms.control - *slow).abs();
        if self.servo_lag_s > 0.0 && dt_s > 0.0 {
            *slow += (terms.control - *slow) * (1.0 - (-dt_s / self.servo_lag_s).exp());
        } else {
            *slow = terms.control;
        }
        self.servo_allow = if fresh.max() > 0.0 && out {
            fresh.inf(&self.servo_allow)
        } else {
            fresh
        };
        // The band's part: while out, at most what it was when f̂ left the set (from the
        // first sample, also right after a reset; it recovers up to that value).
        let band = terms.uncertainty * self.sigma_k;
        let band = match (out, self.band_cap) {
            (true, Some(cap)) => band.inf(&cap),
            (true, None) => *self.band_cap.insert(band),
            (false, _) => {
                self.band_cap = None;
                band
            }
        };
        self.servo_allow + band
    }

    /// One step: `f` = low-passed f̂, `terms` = the low-passed model terms (damping part
    /// `I⁻¹ D y`, gyroscopic part `−I⁻¹ (y × I y)`, `B u`; rad/s²), `e_m` the observer error
    /// (rad/s).
    pub fn step(&mut self, f: &Vec3, terms: &ModelTerms, e_m: &Vec3, dt_s: f64) -> ResidualOut {
        self.learn(f, dt_s);
        let res = zonotope_distance(
            f,
            &terms.damping,
            &terms.control,
            &terms.gyroscopic,
            self.rho_a,
            self.rho_b,
            self.rho_g,
        );
        // Each axis in units of its floor: the distance without and with the servo-lag
        // allowance (= res / floor when the floors are equal and there is no allowance).
        let (ra, rb, rg) = (self.rho_a, self.rho_b, self.rho_g);
        let scaled = |floor: &Vec3| {
            let w = floor.map(|v| 1.0 / v);
            zonotope_distance(
                &f.component_mul(&w),
                &terms.damping.component_mul(&w),
                &terms.control.component_mul(&w),
                &terms.gyroscopic.component_mul(&w),
                ra,
                rb,
                rg,
            )
        };
        let res_floor = scaled(&self.floor_axis);
        let servo_allow = self.servo_allowance(terms, res_floor > 1.0, dt_s);
        let res_w = if servo_allow.max() > 0.0 {
            scaled(&(self.floor_axis + servo_allow))
        } else {
            res_floor
        };
        let fnorm = f.norm();
        // r0 = κσ grows with the disturbance bound: the ball scales with the largest floor's
        // growth over σ + margin (1 without a learnt scatter above σ).
        let ball_scale = (self.floor_axis.max() / self.floor_rad_s2).max(1.0);
        let ball_ratio = e_m.norm() / (self.ball_rad_s * ball_scale);
        let ratio = res_w.max(ball_ratio);
        let above = ratio > 1.0;
        self.above_s = held_for(self.above_s, above, dt_s);
        // A strong excursion (the structured residual far above its floor) has its own,
        // shorter debounce; the ball test keeps the normal one.
        let strong = res_w > self.strong_ratio;
        self.strong_s = held_for(self.strong_s, strong, dt_s);
        let held = self.above_s >= self.hold_s - TIME_EPS_S
            || self.strong_s >= self.strong_hold_s - TIME_EPS_S;
        latch(
            &mut self.detected,
            &mut self.below_s,
            above && held,
            ratio < self.exit_ratio,
            self.clear_s,
            dt_s,
        );
        ResidualOut {
            residual_rad_s2: res,
            f_norm_rad_s2: fnorm,
            // The ‖f̂‖ at which the test would fire along the residual's present direction
            // (exact for equal floors); the smallest floor when f̂ is inside the set.
            threshold_rad_s2: if res_w > 0.0 {
                fnorm - res + res / res_w
            } else {
                fnorm + (self.floor_axis + servo_allow).min()
            },
            above,
            detected: self.detected,
            above_for_s: self.above_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_distance_is_exact() {
        let g = Vec3::new(1.0, 0.0, 0.0);
        let h = Vec3::new(0.0, 1.0, 0.0);
        // Inside the box: only the z component is left.
        assert!((box_distance(&Vec3::new(0.1, -0.1, 0.3), &g, &h, 0.2, 0.2) - 0.3).abs() < 1e-12);
        // Outside in x by 0.3.
        assert!((box_distance(&Vec3::new(0.5, 0.0, 0.0), &g, &h, 0.2, 0.2) - 0.3).abs() < 1e-12);
        // Brute force on a skewed pair.
        let g = Vec3::new(1.0, 0.4, -0.2);
        let h = Vec3::new(0.3, 1.0, 0.5);
        let f = Vec3::new(0.9, -0.4, 0.7);
        let mut brute = f64::INFINITY;
        for i in 0..=400 {
            for j in 0..=400 {
                let a = -0.3 + 0.6 * i as f64 / 400.0;
                let c = -0.3 + 0.6 * j as f64 / 400.0;
                brute = brute.min((f - g * a - h * c).norm());
            }
        }
        let d = box_distance(&f, &g, &h, 0.3, 0.3);
        assert!(d <= brute + 1e-12 && brute - d < 2e-3, "{d} vs {brute}");
        // Never looser than the triangle bound.
        assert!(d >= f.norm() - 0.3 * g.norm() - 0.3 * h.norm() - 1e-12);
    }

    #[test]
    fn zonotope_distance_is_exact() {
        let g = Vec3::new(1.0, 0.4, -0.2);
        let h = Vec3::new(0.3, 1.0, 0.5);
        let k = Vec3::new(-0.2, 0.3, 1.0);
        let brute = |f: &Vec3, k: &Vec3| {
            let n = 60;
            let mut best = f64::INFINITY;
            for i in 0..=n {
                for j in 0..=n {
                    for l in 0..=n {
                        let c = |m: usize| -0.3 + 0.6 * m as f64 / n as f64;
                        best = best.min((f - g * c(i) - h * c(j) - k * c(l)).norm());
                    }
                }
            }
            best
        };
        // Inside, outside, and a flat zonotope (k in the plane of g and h).
        let flat = g * 0.5 - h * 0.7;
        for (f, kk) in [
            (Vec3::new(0.1, -0.1, 0.05), k),
            (Vec3::new(0.9, -0.4, 0.7), k),
            (Vec3::new(-0.2, 1.5, -0.9), k),
            (Vec3::new(0.9, -0.4, 0.7), flat),
            (Vec3::new(0.2, 0.1, 0.6), flat),
        ] {
            let d = zonotope_distance(&f, &g, &h, &kk, 0.3, 0.3, 0.3);
            let b = brute(&f, &kk);
            assert!(d <= b + 1e-12 && b - d < 2e-2, "{d} vs {b} for {f}");
        }
        assert_eq!(
            zonotope_distance(&Vec3::new(0.1, -0.1, 0.05), &g, &h, &k, 0.3, 0.3, 0.3),
            0.0
        );
        // ρ = 0 on the third term is the two-term box.
        let f = Vec3::new(0.9, -0.4, 0.7);
        assert_eq!(
            zonotope_distance(&f, &g, &h, &k, 0.3, 0.3, 0.0),
            box_distance(&f, &g, &h, 0.3, 0.3)
        );
    }

    #[test]
    fn ball_radius_of_the_paper() {
        use crate::params::RbfParams;
        // The paper's P and Qₗ at its σ = 0.5: r0 = 2 λmax(P)/λmin(Qₗ) σ ≈ 1.0 rad/s.
        let p = RbfParams::paper();
        let r0 = ball_radius(&p.p_matrix(), &p.q_lyapunov(), 0.5);
        assert!(r0 > 0.5 && r0 < 5.0, "{r0}");
        // The default Qₗ = 100 P: r0 = 2 λmax(P)/(100 λmin(P)) σ.
        let d = RbfParams::default();
        let r0d = ball_radius(&d.p_matrix(), &d.q_lyapunov(), 0.5);
        let ev = d.p_matrix().symmetric_eigenvalues();
        let (lmin, lmax) = (ev.min(), ev.max());
        assert!(
            (r0d - 2.0 * lmax / (100.0 * lmin) * 0.5).abs() < 1e-12,
            "{r0d}"
        );
    }

    #[test]
    fn debounce_and_hysteresis() {
        let p = DiagnosisParams {
            sigma_rad_s2: 0.2,
            margin_rad_s2: 0.1,
            hold_s: 0.04,
            clear_s: 0.1,
            exit_ratio: 0.8,
            ..Default::default()
        };
        let mut d = ResidualDetector::new(&p, f64::INFINITY);
        let z = ModelTerms::default();
        let zv = Vec3::zeros();
        let big = Vec3::new(0.5, 0.0, 0.0);
        let dt = 0.01;
        // A 30 ms spike does not detect.
        for _ in 0..3 {
            assert!(!d.step(&big, &z, &zv, dt).detected);
        }
        d.step(&zv, &z, &zv, dt);
        // 40 ms above detects on the 4th step.
        let mut when = None;
        for k in 0..10 {
            if d.step(&big, &z, &zv, dt).detected && when.is_none() {
                when = Some(k);
            }
        }
        assert_eq!(when, Some(3));
        // Between exit_ratio·thr and thr: stays detected.
        for _ in 0..50 {
            assert!(d.step(&Vec3::new(0.27, 0.0, 0.0), &z, &zv, dt).detected);
        }
        // Below: clears after clear_s.
        let mut cleared = None;
        for k in 0..20 {
            if !d.step(&Vec3::new(0.1, 0.0, 0.0), &z, &zv, dt).detected && cleared.is_none() {
                cleared = Some(k);
            }
        }
        assert_eq!(cleared, Some(9));
    }

    #[test]
    fn strong_excursion_has_the_shorter_hold() {
        let p = DiagnosisParams {
            sigma_rad_s2: 0.2,
            margin_rad_s2: 0.1,
            hold_s: 0.04,
            strong_ratio: 3.0,
            strong_hold_s: 0.01,
            ..Default::default()
        };
        let z = ModelTerms::default();
        let zv = Vec3::zeros();
        let dt = 0.005;
        let first = |f: Vec3| {
            let mut d = ResidualDetector::new(&p, f64::INFINITY);
            (0..20).find(|_| d.step(&f, &z, &zv, dt).detected)
        };
        // 2× the floor (0.6): the normal 40 ms hold, detected on the 8th step.
        assert_eq!(first(Vec3::new(0.6, 0.0, 0.0)), Some(7));
        // 4× the floor (1.2): 10 ms, the 2nd step.
        assert_eq!(first(Vec3::new(1.2, 0.0, 0.0)), Some(1));
        // Exactly at 3× is not strong.
        assert_eq!(first(Vec3::new(0.9, 0.0, 0.0)), Some(7));
    }

    #[test]
    fn an_error_inside_the_identified_band_is_not_a_fault_and_the_band_does_not_grow_out() {
        let p = DiagnosisParams::default();
        let quiet = ModelTerms {
            uncertainty: Vec3::new(0.0, 0.0, 0.5),
            ..ModelTerms::default()
        };
        // A yaw error of 1.2 rad/s²: beyond σ + margin, inside 3 × the 0.5 band.
        let f = Vec3::new(0.0, 0.0, 1.2);
        assert!(1.2 > p.sigma_rad_s2 + p.margin_rad_s2);
        // In force from the first step, also when f̂ is already out then (right after a reset).
        let mut d = ResidualDetector::new(&p, f64::INFINITY);
        for _ in 0..100 {
            assert!(!d.step(&f, &quiet, &Vec3::zeros(), 0.01).above);
        }
        let off = DiagnosisParams {
            model_sigma_k: 0.0,
            ..p
        };
        let mut d = ResidualDetector::new(&off, f64::INFINITY);
        assert!((0..100).any(|_| d.step(&f, &quiet, &Vec3::zeros(), 0.01).above));
        // Out of the set, a band that grows with the reaction (the deflection that answers a
        // fault) does not widen the floor the fault is judged by.
        let mut d = ResidualDetector::new(&p, f64::INFINITY);
        let big = Vec3::new(0.0, 0.0, 3.0);
        d.step(&Vec3::zeros(), &quiet, &Vec3::zeros(), 0.01);
        assert!(d.step(&big, &quiet, &Vec3::zeros(), 0.01).above);
        let reacting = ModelTerms {
            uncertainty: Vec3::new(0.0, 0.0, 2.0),
            ..ModelTerms::default()
        };
        assert!((0..100).all(|_| d.step(&big, &reacting, &Vec3::zeros(), 0.01).above));
        // A dip of the band while out does not ratchet the cap down: back at its value when
        // f̂ left the set, the band covers an error it covered then.
        let mut d = ResidualDetector::new(&p, f64::INFINITY);
        let out = Vec3::new(0.0, 0.0, 1.6);
        let wide = ModelTerms {
            uncertainty: Vec3::new(0.0, 0.0, 0.6),
            ..ModelTerms::default()
        };
        let narrow = ModelTerms {
            uncertainty: Vec3::new(0.0, 0.0, 0.05),
            ..ModelTerms::default()
        };
        d.step(&Vec3::zeros(), &wide, &Vec3::zeros(), 0.01);
        assert!(!d.step(&out, &wide, &Vec3::zeros(), 0.01).above);
        assert!(
            d.step(&out, &narrow, &Vec3::zeros(), 0.01).above,
            "the band dipped"
        );
        let r = d.step(&out, &wide, &Vec3::zeros(), 0.01);
        assert!(!r.above, "{r:?}");
        d.reset();
        assert!(
            !d.step(&out, &wide, &Vec3::zeros(), 0.01).above,
            "after a reset"
        );
    }

    #[test]
    fn model_error_is_not_a_fault() {
        let p = DiagnosisParams::default();
        let mut d = ResidualDetector::new(&p, f64::INFINITY);
        let t = ModelTerms {
            damping: Vec3::new(-3.0, 0.5, 0.1),
            gyroscopic: Vec3::new(0.1, -0.4, 0.05),
            control: Vec3::new(2.0, -1.0, 0.3),
            uncertainty: Vec3::zeros(),
        };
        // 20 % error on every term plus a disturbance at the bound.
        let f = t.damping * 0.2 - t.gyroscopic * 0.2 - t.control * 0.2 + Vec3::new(0.0, 0.0, 0.2);
        for _ in 0..100 {
            assert!(!d.step(&f, &t, &Vec3::zeros(), 0.01).above);
        }
        let f2 = f + Vec3::new(0.0, 0.0, 0.5);
        let o = d.step(&f2, &t, &Vec3::zeros(), 0.01);
        assert!(o.above && o.f_norm_rad_s2 > o.threshold_rad_s2);
    }

    /// Seeded pseudo-random scatter in [-1, 1] (xorshift), so the tests are deterministic.
    fn scatter(state: &mut u64) -> f64 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        (*state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }

    /// The companion's adaptive floor (`companion.floor`): noise adaptation and a 50 ms
    /// servo-lag allowance on top of the defaults.
    fn adaptive() -> DiagnosisParams {
        DiagnosisParams {
            noise_adapt: true,
            servo_lag_uncertainty_s: 0.05,
            ..DiagnosisParams::default()
        }
    }

    #[test]
    fn calibration_learns_the_scatter_and_keeps_it_quiet() {
        let p = adaptive();
        let t = ModelTerms::default();
        let mut rng = 7u64;
        // Scatter of ±4 rad/s² on pitch (turbulence), ±0.3 on roll and yaw.
        let f =
            |rng: &mut u64| Vec3::new(0.3 * scatter(rng), 4.0 * scatter(rng), 0.3 * scatter(rng));
        // Without calibration the fixed floor (σ + margin) calls it a fault.
        let mut fixed = ResidualDetector::new(
            &DiagnosisParams {
                noise_adapt: false,
                ..p
            },
            f64::INFINITY,
        );
        let mut alarms = 0;
        for _ in 0..400 {
            alarms += fixed.step(&f(&mut rng), &t, &Vec3::zeros(), 0.025).detected as usize;
        }
        assert!(alarms > 100, "{alarms}");
        // Two seconds of calibration (a gate's settling), then 60 s judged: no detection.
        let mut d = ResidualDetector::new(&p, f64::INFINITY);
        d.set_calibrating(true);
        for _ in 0..80 {
            d.step(&f(&mut rng), &t, &Vec3::zeros(), 0.025);
        }
        assert!(d.set_calibrating(false));
        let rms = d.noise_rms_rad_s2();
        // Uniform on ±a: RMS a/√3.
        assert!((rms[1] - 4.0 / 3f64.sqrt()).abs() < 0.4, "{rms:?}");
        for _ in 0..2400 {
            assert!(!d.step(&f(&mut rng), &t, &Vec3::zeros(), 0.025).detected);
        }
        // A persistent 30 rad/s² roll moment (a hard-over) is still declared, in 2 samples.
        let mut n = 0;
        while !d
            .step(
                &(f(&mut rng) + Vec3::new(30.0, 0.0, 0.0)),
                &t,
                &Vec3::zeros(),
                0.025,
            )
            .detected
        {
            n += 1;
            assert!(n < 10);
        }
    }

    #[test]
    fn a_fault_does_not_teach_itself_into_the_floor() {
        // Judging (not calibrating): a step of 1.5 × the floor on one axis, never learnt
        // faster than noise_rise_per_s allows, is declared after the hold.
        let p = adaptive();
        let t = ModelTerms::default();
        let mut d = ResidualDetector::new(&p, f64::INFINITY);
        let floor = d.floor_rad_s2();
        for _ in 0..1000 {
            d.step(&Vec3::zeros(), &t, &Vec3::zeros(), 0.004);
        }
        let step = Vec3::new(0.0, 0.0, 1.5 * floor);
        let mut detected_at = None;
        for k in 0..250 {
            if d.step(&step, &t, &Vec3::zeros(), 0.004).detected {
                detected_at = Some(k);
                break;
            }
        }
        let k = detected_at.expect("declared");
        assert!(k as f64 * 0.004 <= p.hold_s + 0.01, "{k}");
        // After 1 s of the fault the floor has risen by at most ×2.
        for _ in 0..250 {
            d.step(&step, &t, &Vec3::zeros(), 0.004);
        }
        assert!(d.floor_axis_rad_s2()[2] <= 2.0 * floor + 1e-9);
    }

    #[test]
    fn the_servo_lag_allowance_covers_a_command_step_not_a_fault() {
        let p = adaptive();
        let floor = p.sigma_rad_s2 + p.margin_rad_s2;
        let dt = 0.025;
        // A mode change: B u steps by 10 rad/s² on roll; the real servo is slower than the
        // model, so f̂ shows −(the model's lead), decaying from 4 rad/s² over 0.1 s (beyond
        // what ρ_B = 0.2 of B u explains).
        let mut d = ResidualDetector::new(&p, f64::INFINITY);
        let still = ModelTerms::default();
        for _ in 0..40 {
            d.step(&Vec3::zeros(), &still, &Vec3::zeros(), dt);
        }
        let moved = ModelTerms {
            control: Vec3::new(10.0, 0.0, 0.0),
            ..still
        };
        assert!(!d.step(&Vec3::zeros(), &moved, &Vec3::zeros(), dt).above);
        for k in 0..4 {
            let f = Vec3::new(-4.0 * 0.8f64.powi(k), 0.0, 0.0);
            assert!(!d.step(&f, &moved, &Vec3::zeros(), dt).detected, "{k}");
        }
        // The same f̂ without the command step is a fault (it is well above the floor).
        let mut e = ResidualDetector::new(&p, f64::INFINITY);
        let mut hit = false;
        for k in 0..4 {
            let f = Vec3::new(-4.0 * 0.8f64.powi(k), 0.0, 0.0);
            hit |= e.step(&f, &still, &Vec3::zeros(), dt).detected;
        }
        assert!(hit && 4.0 > 3.0 * floor);
        // A fault first, the command reacting with it: the reaction does not widen the floor.
        let mut g = ResidualDetector::new(&p, f64::INFINITY);
        for _ in 0..40 {
            g.step(&Vec3::zeros(), &still, &Vec3::zeros(), dt);
        }
        let f = Vec3::new(-2.0, 0.0, 0.0);
        assert!(g.step(&f, &still, &Vec3::zeros(), dt).above);
        let react = ModelTerms {
            control: Vec3::new(1.0, 0.0, 0.0),
            ..still
        };
        let mut declared = false;
        for _ in 0..3 {
            declared |= g.step(&f, &react, &Vec3::zeros(), dt).detected;
        }
        assert!(declared);
    }
}
