//! Seed 003's fault indicator (Wang et al., eqs. 29-31), applied per component to a fault
//! estimate (here f̂, rad/s²; in the seed the particle filter's rudder-effect deduction Δû).
//!
//! Input per step: one 3-vector sample x(k) (any unit). Output: d(k) per component
//! (dimensionless); a fault is indicated when d(k) > β.
//!
//! ```text
//! x̄(k)  = 1/L1 Σ_{j} x(k−j)                                   (eq. 29, window mean)
//! S1(k) = 1/(L1−1) Σ_{j} [x(k−j) − x̄₀]²,  x̄₀ = 0             (eq. 31, about the nominal mean)
//! S2(k) = 1/(L1−1) Σ_{j} [x(k−j) − x̄(k)]²                     (eq. 31, about the window mean)
//! d(k)  = S1/P̄ − ln(S2/P̄) − 1                                  (eq. 30)
//! ```
//!
//! **(reading)** The seed's eq. 31 writes `Δū` in S1 and `Δū(k)` in S2; its text says Δū is
//! the mean of the actual deduction, 0 in normal condition, and eq. 29 defines the window
//! mean of the estimate. So S1 is taken about the nominal mean 0 and S2 about the window
//! mean; P̄ is the nominal variance of the estimate (a parameter: the seed determines it, like
//! β, "by past experience"). With `S1 = S2 + L1/(L1−1) x̄²`, d = (S2/P̄ − ln(S2/P̄) − 1) + x̄²/P̄·…,
//! i.e. twice the Kullback-Leibler divergence of N(x̄, S2) from the nominal N(0, P̄): zero iff
//! the window looks nominal, growing with a mean shift (x̄²/P̄) and with a variance change in
//! either direction. The window holds the current sample and the L1 − 1 before it (the seed
//! sums k−1 … k−L1; the one-sample shift does not matter).
//!
//! Sums are kept incrementally and recomputed from the buffer every L1 samples (rounding).

use super::debounce::{held_for, latch};
use super::params::{DiagnosisParams, TIME_EPS_S};
use crate::Vec3;

/// The debounce of the indicator mode: d(k) > β for `hold_s` detects, below `exit_ratio` β for
/// `clear_s` clears (the residual's rules).
#[derive(Debug, Clone, Copy, Default)]
pub struct IndicatorDebounce {
    above_s: f64,
    below_s: f64,
    detected: bool,
}

impl IndicatorDebounce {
    /// One sample of d: (above β now, debounced detection).
    pub fn step(&mut self, d: f64, p: &DiagnosisParams, dt_s: f64) -> (bool, bool) {
        let above = d > p.indicator_beta;
        self.above_s = held_for(self.above_s, above, dt_s);
        latch(
            &mut self.detected,
            &mut self.below_s,
            above && self.above_s >= p.hold_s - TIME_EPS_S,
            d < p.exit_ratio * p.indicator_beta,
            p.clear_s,
            dt_s,
        );
        (above, self.detected)
    }
}

#[derive(Debug, Clone)]
pub struct FaultIndicator {
    buf: Vec<Vec3>,
    next: usize,
    count: usize,
    sum: Vec3,
    sum2: Vec3,
    p_bar: f64,
    since_refresh: usize,
}

impl FaultIndicator {
    /// Window of `l1` ≥ 3 samples (clamped), nominal variance `p_bar` > 0.
    pub fn new(l1: usize, p_bar: f64) -> Self {
        let l1 = l1.max(3);
        Self {
            buf: vec![Vec3::zeros(); l1],
            next: 0,
            count: 0,
            sum: Vec3::zeros(),
            sum2: Vec3::zeros(),
            p_bar,
            since_refresh: 0,
        }
    }

    pub fn reset(&mut self) {
        self.buf.iter_mut().for_each(|v| *v = Vec3::zeros());
        self.next = 0;
        self.count = 0;
        self.sum = Vec3::zeros();
        self.sum2 = Vec3::zeros();
        self.since_refresh = 0;
    }

    /// Add a sample; returns d(k) per component (0 until the window is full).
    pub fn push(&mut self, x: &Vec3) -> Vec3 {
        let l1 = self.buf.len();
        let old = self.buf[self.next];
        if self.count == l1 {
            self.sum -= old;
            self.sum2 -= old.component_mul(&old);
        } else {
            self.count += 1;
        }
        self.buf[self.next] = *x;
        self.sum += x;
        self.sum2 += x.component_mul(x);
        self.next = (self.next + 1) % l1;
        self.since_refresh += 1;
        if self.since_refresh >= l1 {
            self.since_refresh = 0;
            self.sum = Vec3::zeros();
            self.sum2 = Vec3::zeros();
            for v in &self.buf[..] {
                self.sum += v;
                self.sum2 += v.component_mul(v);
            }
        }
        if self.count < l1 {
            return Vec3::zeros();
        }
        let n = l1 as f64;
        let mut d = Vec3::zeros();
        for i in 0..3 {
            let s1 = self.sum2[i] / (n - 1.0);
            let s2 = ((self.sum2[i] - self.sum[i] * self.sum[i] / n) / (n - 1.0))
                .max(1e-12 * self.p_bar);
            d[i] = s1 / self.p_bar - (s2 / self.p_bar).ln() - 1.0;
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{rngs::StdRng, SeedableRng};

    #[test]
    fn nominal_window_is_near_zero_and_a_mean_shift_is_large() {
        let mut ind = FaultIndicator::new(200, 0.01);
        let mut rng = StdRng::seed_from_u64(4);
        let mut d = Vec3::zeros();
        for _ in 0..2000 {
            let x = Vec3::from_fn(|_, _| 0.1 * crate::noise::gauss(&mut rng));
            d = ind.push(&x);
        }
        assert!(d.max() < 0.1, "{d}");
        for _ in 0..200 {
            let x = Vec3::from_fn(|_, _| 0.1 * crate::noise::gauss(&mut rng))
                + Vec3::new(0.5, 0.0, 0.0);
            d = ind.push(&x);
        }
        // Mean shift 0.5 with P̄ = 0.01: d ≈ 0.25/0.01 = 25.
        assert!(d[0] > 20.0 && d[1] < 0.2, "{d}");
    }

    #[test]
    fn matches_the_closed_form() {
        let mut ind = FaultIndicator::new(4, 2.0);
        let xs = [1.0, 2.0, 4.0, 7.0];
        let mut d = Vec3::zeros();
        for x in xs {
            d = ind.push(&Vec3::new(x, 0.0, 0.0));
        }
        let mean = 3.5;
        let s1: f64 = xs.iter().map(|x| x * x).sum::<f64>() / 3.0;
        let s2: f64 = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / 3.0;
        assert!((d[0] - (s1 / 2.0 - (s2 / 2.0).ln() - 1.0)).abs() < 1e-12);
    }
}
