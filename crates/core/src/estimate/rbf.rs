//! Seed 000's adaptive observer with an RBF-network fault approximator (eqs. 9-19).
//!
//! ```text
//! x̂̇ = A(y) x̂ + B u + E f̂ + K (ŷ − y) + Q,     ŷ = x̂,   K = −(½ P⁻¹ Qₗ + A(y))   (eq. 12)
//! f̂ = Ŵᵀ η(e_m),  e_m = x̂ − y,  η_i(e) = exp(−‖e − ξ_i‖² / ζ_i²)
//! Ŵ̇ = −γ η e_mᵀ P E + c0 γ (e_mᵀ P E Ŵᵀ η) / M_w² · Ŵ
//! c0 = 1 if ‖Ŵ‖_F > M_w and e_mᵀ P E Ŵᵀ η < 0, else 0
//! ```
//!
//! `A` is evaluated at the measured rate `y` (the paper's `A(x)` with `x = y`, `C = I`) and
//! `K` is recomputed from it every step, so the error dynamics are exactly
//! `ė_m = −½ P⁻¹ Qₗ e_m + f̂ − f − r`.
//!
//! **(reading)** The projection's signs did not survive extraction. As printed, the
//! correction would act when the unprojected law already shrinks ‖Ŵ‖. The law above is
//! the standard projection for the gradient term `−γ η e_mᵀ P E` with `e_m = x̂ − y`: it
//! engages when ‖Ŵ‖ exceeds `M_w` and the gradient would grow it, and removes (most of) the
//! radial component, so that ‖Ŵ‖ stays near `M_w` (tested).
//!
//! Discretisation: semi-implicit (symplectic) Euler over the sample interval `dt_s`: Ŵ is
//! advanced first and x̂ is then advanced with the f̂ of the new weights, with the input `u`
//! that was applied over that interval (the sample carries it). Explicit Euler on the pair
//! (e_m, Ŵ) adds energy every step (the weight loop is a lightly damped oscillator at high γ),
//! so f̂ would ring in closed loop; the symplectic update does not. Because Euler's O(dt²)
//! term can still grow ‖Ŵ‖ when the gradient is large, an update that would leave the ball
//! ‖Ŵ‖ ≤ max(M_w, previous ‖Ŵ‖) is scaled back onto it (discrete projection). A sample
//! interval longer than half the inverse of the fastest error-dynamics rate (max(λmax(H), ω),
//! below) is split into equal sub-steps with the same u, so that slow telemetry cannot make
//! the discretisation unstable. With two sub-steps (sample intervals up to twice that bound,
//! ≈ 7.9 ms with the defaults: the built-in SITL's 250 Hz) the second one uses the new
//! sample's y, as before; with more (25-50 Hz telemetry: 6-7 sub-steps) sub-step i uses y
//! interpolated linearly between the two samples, which removes most of the f̂ bias that a
//! held y leaves at low rates (figures printed by `low_rates_rbf`).
//!
//! Per-second and per-sample parameters: Qₗ and P set H = ½ P⁻¹ Qₗ in 1/s, γ is an
//! adaptation gain per second (Ŵ̇ is integrated over the sample interval), M_w, the centres
//! and the width are in the residual's units (rad/s). None is per sample: the observer's
//! dynamics do not change with the telemetry rate, only the sub-step count does.
//!
//! Weight-loop dynamics: near e_m = 0 (η ≈ constant) the pair (e_m, f̂) obeys
//! `ë_m + H ė_m + γ‖η‖² P e_m ≈ −ḟ − ṙ` — a second-order loop with ω² ≈ γ‖η‖²λ(P) and
//! damping set by H = ½ P⁻¹ Qₗ. A weakly damped loop (small H against ω) makes f̂ ring on
//! gyro noise and, under model mismatch, through the FTC's compensation, so the default Qₗ is
//! a multiple of P that makes H = ½ P⁻¹ Qₗ a scalar large enough to damp the weight loop; see
//! [`RbfParams::default`](crate::params::RbfParams).
//!
//! Network: `N = g³` nodes whose centres form a `g × g × g` grid over
//! `[−span, span]³` (rad/s) of the residual space, all with width ζ. The paper does not
//! give N, ξ, ζ or M_w; see [`RbfParams`] for the chosen defaults and why.

use super::{Estimate, FaultEstimator, Sample};
use crate::model::ControlModel;
use crate::params::RbfParams;
use crate::{Mat3, Vec3};

/// The observer. Buffers are allocated once in [`RbfObserver::new`].
#[derive(Debug, Clone)]
pub struct RbfObserver {
    model: ControlModel,
    p: Mat3,
    /// ½ P⁻¹ Qₗ: the designed error dynamics (1/s).
    h: Mat3,
    gamma: f64,
    m_w: f64,
    inv_width2: f64,
    /// Grid coordinates of the centres on one axis (the grid is the same on all three).
    grid: Vec<f64>,
    /// Per-axis Gaussian factors exp(−(e_a − c)²/ζ²), 3 × grid, reused every step.
    axis_eta: Vec<[f64; 3]>,
    centres: Vec<Vec3>,
    w: Vec<Vec3>,
    eta: Vec<f64>,
    // State carried between steps.
    x_hat: Vec3,
    primed: bool,
    /// A(y) x̂ + K e_m + Q from the previous step (rad/s²); E f̂ (updated weights) and B u
    /// are added when the step is taken.
    partial_rate: Vec3,
    /// Ŵ̇ from the previous step is applied by recomputing it from these.
    prev_e: Vec3,
    prev_proj: f64,
    /// Longest integration step (s); longer sample intervals are split.
    max_substep_s: f64,
    /// The previous sample's gyro (rad/s), for the interpolation of long intervals.
    y_prev: Vec3,
}

impl RbfObserver {
    /// Build from validated parameters.
    pub fn new(model: ControlModel, params: &RbfParams) -> Self {
        let p = params.p_matrix();
        // P is validated symmetric positive definite.
        let p_inv = p.try_inverse().unwrap_or_else(Mat3::identity);
        let h = 0.5 * p_inv * params.q_lyapunov();
        let g = params.grid_per_axis;
        let coord = |i: usize| {
            if g == 1 {
                0.0
            } else {
                -params.centre_span_rad_s
                    + 2.0 * params.centre_span_rad_s * i as f64 / (g - 1) as f64
            }
        };
        let grid: Vec<f64> = (0..g).map(coord).collect();
        let mut centres = Vec::with_capacity(g * g * g);
        for i in 0..g {
            for j in 0..g {
                for k in 0..g {
                    centres.push(Vec3::new(coord(i), coord(j), coord(k)));
                }
            }
        }
        let n = centres.len();
        // Longest integration step (s): half the inverse of the fastest rate of the error
        // dynamics, max(λmax(H), ω) with ω² ≤ γ N λmax(P) the weight loop's (η ≤ 1).
        let lmax = |m: &Mat3| {
            m.symmetric_eigenvalues()
                .iter()
                .cloned()
                .fold(0.0_f64, f64::max)
        };
        let h_sym = 0.5 * (h + h.transpose());
        let omega = (params.gamma * n as f64 * lmax(&p)).sqrt();
        let max_substep_s = 0.5 / lmax(&h_sym).max(omega).max(1e-9);
        Self {
            model,
            p,
            h,
            gamma: params.gamma,
            m_w: params.weight_bound,
            inv_width2: 1.0 / (params.width_rad_s * params.width_rad_s),
            axis_eta: vec![[0.0; 3]; grid.len()],
            grid,
            centres,
            w: vec![Vec3::zeros(); n],
            eta: vec![0.0; n],
            x_hat: Vec3::zeros(),
            primed: false,
            partial_rate: Vec3::zeros(),
            prev_e: Vec3::zeros(),
            prev_proj: 0.0,
            max_substep_s,
            y_prev: Vec3::zeros(),
        }
    }

    /// Number of RBF nodes N.
    pub fn nodes(&self) -> usize {
        self.centres.len()
    }

    /// Frobenius norm of Ŵ.
    pub fn weight_norm(&self) -> f64 {
        self.w.iter().map(|w| w.norm_squared()).sum::<f64>().sqrt()
    }

    /// The designed error-dynamics matrix ½ P⁻¹ Qₗ (1/s).
    pub fn error_dynamics(&self) -> &Mat3 {
        &self.h
    }

    /// Evaluate η(e) into the buffer and return f̂ = Ŵᵀ η.
    ///
    /// The centres form a grid, so `exp(−‖e − ξ‖²/ζ²) = Π_a exp(−(e_a − ξ_a)²/ζ²)`: 3g
    /// exponentials instead of g³ (same value to rounding; tested against the direct form).
    #[inline]
    fn evaluate(&mut self, e: &Vec3) -> Vec3 {
        for (c, ax) in self.grid.iter().zip(self.axis_eta.iter_mut()) {
            for a in 0..3 {
                let d = e[a] - c;
                ax[a] = (-d * d * self.inv_width2).exp();
            }
        }
        let g = self.grid.len();
        let mut f = Vec3::zeros();
        let mut n = 0;
        for i in 0..g {
            for j in 0..g {
                let ij = self.axis_eta[i][0] * self.axis_eta[j][1];
                for k in 0..g {
                    let v = ij * self.axis_eta[k][2];
                    self.eta[n] = v;
                    f += self.w[n] * v;
                    n += 1;
                }
            }
        }
        f
    }

    /// After x̂ has moved: e_m, η and f̂ at the measured `y`, and the terms that the next
    /// (sub-)step needs. Returns (e_m, f̂).
    #[inline]
    fn post_step(&mut self, y: &Vec3, a: &Mat3, k: &Mat3) -> (Vec3, Vec3) {
        let e = self.x_hat - y;
        let f_hat = self.evaluate(&e);
        self.partial_rate = a * self.x_hat + k * e + self.model.q();
        self.prev_e = e;
        self.prev_proj = (self.p * e).dot(&f_hat);
        (e, f_hat)
    }

    /// Ŵ += dt·Ŵ̇ with the gradient and projection terms evaluated at the previous step.
    #[inline]
    fn update_weights(&mut self, dt_s: f64) {
        // e_mᵀ P E (E = I): a row vector, stored as a column.
        let pe = self.p * self.prev_e;
        let proj = self.prev_proj;
        let norm2: f64 = self.w.iter().map(|w| w.norm_squared()).sum();
        let c0 = norm2 > self.m_w * self.m_w && proj < 0.0;
        let k_proj = if c0 {
            self.gamma * proj / (self.m_w * self.m_w)
        } else {
            0.0
        };
        let mut new_norm2 = 0.0;
        for (w, &eta) in self.w.iter_mut().zip(&self.eta) {
            let dw = -self.gamma * eta * pe + k_proj * *w;
            *w += dw * dt_s;
            new_norm2 += w.norm_squared();
        }
        // Discrete projection: Euler's O(dt²) term can still push ‖Ŵ‖ outwards, so a step
        // that leaves the ball ‖Ŵ‖ ≤ M_w is scaled back onto max(M_w, previous ‖Ŵ‖).
        let cap2 = (self.m_w * self.m_w).max(norm2);
        if new_norm2 > cap2 {
            let k = (cap2 / new_norm2).sqrt();
            self.w.iter_mut().for_each(|w| *w *= k);
        }
    }
}

impl FaultEstimator for RbfObserver {
    fn name(&self) -> &'static str {
        "rbf"
    }

    /// The model is scheduled and the pending rate `A(y) x̂ + K e_m + Q` of the last sample
    /// is recomputed with it, so the next interval is integrated with the new condition.
    fn set_condition(&mut self, condition: &crate::model::FlightCondition) {
        self.model = self.model.scheduled(condition);
        if self.primed {
            let y = self.x_hat - self.prev_e;
            let a = self.model.a(&y);
            let k = -(self.h + a);
            self.partial_rate = a * self.x_hat + k * self.prev_e + self.model.q();
        }
    }

    fn reset(&mut self) {
        self.w.iter_mut().for_each(|w| *w = Vec3::zeros());
        self.primed = false;
        self.prev_e = Vec3::zeros();
        self.prev_proj = 0.0;
    }

    fn step(&mut self, s: &Sample, dt_s: f64) -> Estimate {
        let y = s.gyro_rad_s;
        let a = self.model.a(&y);
        let k = -(self.h + a);
        if self.primed {
            // Semi-implicit (symplectic) Euler over the interval: Ŵ first, then x̂ with the
            // f̂ of the updated weights (at the previous η), using the input applied during it.
            // An interval longer than `max_substep_s` is split (same y and u throughout).
            let n = (dt_s / self.max_substep_s).ceil().max(1.0);
            let h_s = dt_s / n;
            let bu = self.model.b() * s.surfaces_rad;
            for i in 0..n as usize {
                if i > 0 && n > 2.0 {
                    // Slow telemetry: the measurement interpolated between the samples.
                    let y_i = self.y_prev + (y - self.y_prev) * (i as f64 / n);
                    let a_i = self.model.a(&y_i);
                    self.post_step(&y_i, &a_i, &(-(self.h + a_i)));
                } else if i > 0 {
                    self.post_step(&y, &a, &k);
                }
                self.update_weights(h_s);
                let mut f_new = Vec3::zeros();
                for (w, &eta) in self.w.iter().zip(&self.eta) {
                    f_new += w * eta;
                }
                self.x_hat += (self.partial_rate + f_new + bu) * h_s;
            }
        } else {
            self.x_hat = y;
            self.primed = true;
        }
        let (e, f_hat) = self.post_step(&y, &a, &k);
        self.y_prev = y;
        Estimate {
            x_hat_rad_s: self.x_hat,
            fault_rad_s2: f_hat,
            residual_rad_s: e,
            sensor_fault_rad_s: Vec3::zeros(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Airframe, SurfaceVec};

    fn observer(params: &RbfParams) -> RbfObserver {
        RbfObserver::new(ControlModel::from_airframe(&Airframe::cao2019()), params)
    }

    #[test]
    fn separable_evaluation_equals_direct_form() {
        let mut o = observer(&RbfParams::default());
        for (n, w) in o.w.iter_mut().enumerate() {
            *w = Vec3::new(n as f64 * 0.01, -0.02, 0.03 * (n % 5) as f64);
        }
        let e = Vec3::new(0.13, -0.4, 0.27);
        let f = o.evaluate(&e);
        let mut direct = Vec3::zeros();
        for (c, w) in o.centres.iter().zip(&o.w) {
            direct += w * (-(e - c).norm_squared() * o.inv_width2).exp();
        }
        assert!((f - direct).norm() < 1e-13 * (1.0 + direct.norm()));
    }

    #[test]
    fn lyapunov_identity_of_eq_11() {
        let params = RbfParams::default();
        let o = observer(&params);
        // A + K C = −H, and P(−H) + (−H)ᵀP = −Qₗ.
        let lhs = params.p_matrix() * (-o.h) + (-o.h).transpose() * params.p_matrix();
        assert!((lhs + params.q_lyapunov()).norm() < 1e-9);
    }

    #[test]
    fn estimates_a_constant_fault_on_the_model_itself() {
        // Integrate the model exactly with a constant additive fault and check f̂ → f.
        let params = RbfParams::default();
        let mut o = observer(&params);
        let model = ControlModel::from_airframe(&Airframe::cao2019());
        let f = Vec3::new(0.5, -0.3, 0.2);
        let est = crate::estimate::fly_model_with_fault(&mut o, &model, f, 0, 20_000);
        assert!((est.fault_rad_s2 - f).norm() < 1e-2, "{}", est.fault_rad_s2);
    }

    #[test]
    fn projection_bounds_the_weights() {
        let params = RbfParams {
            weight_bound: 0.5,
            ..RbfParams::default()
        };
        let mut o = observer(&params);
        let u = SurfaceVec::zeros();
        // A measurement that keeps running away: without projection ‖Ŵ‖ grows without bound.
        let mut max: f64 = 0.0;
        for k in 0..20_000 {
            let y = Vec3::new(-(k as f64) * 1e-3, 0.0, 0.0);
            o.step(
                &Sample {
                    t_s: k as f64 * 1e-3,
                    gyro_rad_s: y,
                    surfaces_rad: u,
                },
                1e-3,
            );
            max = max.max(o.weight_norm());
        }
        assert!(max < 0.5 * 1.05, "‖Ŵ‖ reached {max}");
    }

    /// Telemetry rates (1 ms built-in, 50, 40, 25 Hz): stable, unbiased, converging. Prints
    /// the figures (`cargo test -p mavftc-core --release low_rates -- --nocapture`).
    #[test]
    fn low_rates_rbf() {
        let model = ControlModel::from_airframe(&Airframe::cao2019());
        let f = Vec3::new(0.5, -0.3, 0.2);
        for dt in [1e-3, 4e-3, 20e-3, 25e-3] {
            let mut o = observer(&RbfParams::default());
            let r = crate::estimate::fly_model_sampled(&mut o, &model, f, 2.0, 8.0, dt);
            println!(
                "rbf dt {:>5.1} ms: bias {:.2e} rad/s2, converged {:.3} s, max |f| {:.3}",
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
