//! Gyro (rate-sensor) fault detection against the attitude.
//!
//! Inputs per step: measured rates y (rad/s, body FRD), attitude as Euler ZYX angles (rad),
//! `dt_s`. Output: [`GyroOut`]: per-axis discrepancy (rad/s), detection, bias and drift
//! estimates, the axis.
//!
//! The body rates implied by the attitude over the last interval are
//! `ω_att = body_rates_from_euler(φ̄, Δφ/dt)` (seed 000 eq. 2; angle differences wrapped to
//! (−π, π], evaluated at the interval's mid attitude); they are compared with the mean gyro
//! reading over the same interval, `(y_k + y_{k−1})/2`. The discrepancy `d = ȳ − ω_att` is
//! low-passed (time constant `gyro_tau_s`); an axis with `|d_lp| > gyro_bias_rad_s` for
//! `gyro_hold_s` is a gyro fault on that axis. After detection the raw discrepancy is
//! regressed on time (window `gyro_drift_window_s`): a slope above `gyro_drift_rad_s2` is a
//! drift, otherwise a bias of `d_lp`. The Euler rates are singular at θ = ±90°: samples with
//! |cos θ| < 0.1 are skipped.
//!
//! This assumes the attitude is independent of the gyro (e.g. the simulator's truth, or an
//! estimator that does not integrate the same gyro); an attitude estimate that integrates the
//! faulty gyro hides the bias. **Without attitude, gyro faults are not isolable by this
//! detector**: a gyro bias b enters the observer as an actuator-like fault ≈ −A(y) b and is
//! reported as such.

use super::debounce::release_after;
use super::params::{DiagnosisParams, TIME_EPS_S};
use crate::kinematics::{body_rates_from_euler, wrap_pi};
use crate::Vec3;

/// One step's result.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GyroOut {
    /// Low-passed discrepancy gyro − attitude rates (rad/s).
    pub discrepancy_rad_s: Vec3,
    /// Axis above threshold before debounce.
    pub above: Option<usize>,
    pub detected: bool,
    pub axis: Option<usize>,
    /// Bias estimate on the detected axis (rad/s).
    pub bias_rad_s: f64,
    /// Drift rate estimate (rad/s²), NaN until enough data.
    pub drift_rad_s2: f64,
    pub is_drift: bool,
}

#[derive(Debug, Clone)]
pub struct GyroMonitor {
    tau_s: f64,
    thr_rad_s: f64,
    hold_s: f64,
    clear_s: f64,
    exit_ratio: f64,
    window_s: f64,
    drift_thr: f64,
    prev: Option<(Vec3, Vec3)>,
    d_lp: Vec3,
    above_s: [f64; 3],
    below_s: f64,
    detected: Option<usize>,
    // Slope regression (EW) of the raw discrepancy on the detected axis since detection.
    t_since_s: f64,
    sw: f64,
    st: f64,
    sd: f64,
    stt: f64,
    std_: f64,
}

impl GyroMonitor {
    pub fn new(p: &DiagnosisParams) -> Self {
        Self {
            tau_s: p.gyro_tau_s,
            thr_rad_s: p.gyro_bias_rad_s,
            hold_s: p.gyro_hold_s,
            clear_s: p.clear_s,
            exit_ratio: p.exit_ratio,
            window_s: p.gyro_drift_window_s,
            drift_thr: p.gyro_drift_rad_s2,
            prev: None,
            d_lp: Vec3::zeros(),
            above_s: [0.0; 3],
            below_s: 0.0,
            detected: None,
            t_since_s: 0.0,
            sw: 0.0,
            st: 0.0,
            sd: 0.0,
            stt: 0.0,
            std_: 0.0,
        }
    }

    pub fn reset(&mut self) {
        *self = Self {
            prev: None,
            d_lp: Vec3::zeros(),
            above_s: [0.0; 3],
            below_s: 0.0,
            detected: None,
            ..self.clone()
        };
        self.reset_regression();
    }

    fn reset_regression(&mut self) {
        self.t_since_s = 0.0;
        (self.sw, self.st, self.sd, self.stt, self.std_) = (0.0, 0.0, 0.0, 0.0, 0.0);
    }

    /// The body rates implied by two attitudes `dt_s` apart (rad/s); `None` near θ = ±90°.
    pub fn attitude_rates(e0: &Vec3, e1: &Vec3, dt_s: f64) -> Option<Vec3> {
        if dt_s <= 0.0 {
            return None;
        }
        let d = Vec3::new(
            wrap_pi(e1[0] - e0[0]),
            wrap_pi(e1[1] - e0[1]),
            wrap_pi(e1[2] - e0[2]),
        );
        let mid = e0 + d * 0.5;
        if mid[1].cos().abs() < 0.1 {
            return None;
        }
        Some(body_rates_from_euler(&mid, &(d / dt_s)))
    }

    pub fn step(&mut self, gyro_rad_s: &Vec3, euler_rad: &Vec3, dt_s: f64) -> GyroOut {
        let prev = self.prev.replace((*gyro_rad_s, *euler_rad));
        let raw = match prev.and_then(|(g0, e0)| {
            Self::attitude_rates(&e0, euler_rad, dt_s).map(|w| (g0 + gyro_rad_s) * 0.5 - w)
        }) {
            Some(d) => d,
            None => return self.out(None),
        };
        let a = 1.0 - (-dt_s / self.tau_s).exp();
        self.d_lp += (raw - self.d_lp) * a;
        let mut above = None;
        let mut worst = 0.0;
        for i in 0..3 {
            let r = self.d_lp[i].abs() / self.thr_rad_s;
            if r > 1.0 {
                self.above_s[i] += dt_s;
                if r > worst {
                    worst = r;
                    above = Some(i);
                }
            } else {
                self.above_s[i] = 0.0;
            }
        }
        match self.detected {
            None => {
                if let Some(i) = above.filter(|&i| self.above_s[i] >= self.hold_s - TIME_EPS_S) {
                    self.detected = Some(i);
                    self.below_s = 0.0;
                    self.reset_regression();
                }
            }
            Some(i) => {
                let low = self.d_lp[i].abs() < self.exit_ratio * self.thr_rad_s;
                if release_after(&mut self.below_s, low, self.clear_s, dt_s) {
                    self.detected = None;
                }
                let w = (-dt_s / self.window_s).exp();
                self.t_since_s += dt_s;
                let t = self.t_since_s;
                let d = raw[i];
                self.sw = self.sw * w + 1.0;
                self.st = self.st * w + t;
                self.sd = self.sd * w + d;
                self.stt = self.stt * w + t * t;
                self.std_ = self.std_ * w + t * d;
            }
        }
        self.out(above)
    }

    fn out(&self, above: Option<usize>) -> GyroOut {
        let mut o = GyroOut {
            discrepancy_rad_s: self.d_lp,
            above,
            drift_rad_s2: f64::NAN,
            ..Default::default()
        };
        if let Some(i) = self.detected {
            o.detected = true;
            o.axis = Some(i);
            o.bias_rad_s = self.d_lp[i];
            if self.t_since_s >= 0.5 * self.window_s {
                let var = self.stt / self.sw - (self.st / self.sw).powi(2);
                if var > 0.0 {
                    let slope =
                        (self.std_ / self.sw - self.st * self.sd / (self.sw * self.sw)) / var;
                    o.drift_rad_s2 = slope;
                    o.is_drift = slope.abs() > self.drift_thr;
                }
            }
        }
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::euler_rates_from_body;

    /// Integrate the attitude from true rates and feed a biased/drifting gyro.
    fn fly(fault: impl Fn(f64) -> f64, axis: usize) -> (Option<f64>, GyroOut) {
        let p = DiagnosisParams::default();
        let mut m = GyroMonitor::new(&p);
        let dt = 1e-3;
        let mut e = Vec3::new(0.1, 0.05, 3.1); // yaw near π: wrapping is exercised
        let mut first = None;
        let mut last = GyroOut::default();
        for k in 0..3000 {
            let t = k as f64 * dt;
            let w = Vec3::new(0.3 * t.cos(), 0.1 * (0.5 * t).sin(), 0.4);
            let mut y = w;
            if t >= 1.0 {
                y[axis] += fault(t - 1.0);
            }
            last = m.step(&y, &e, dt);
            if last.detected && first.is_none() {
                first = Some(t - 1.0);
            }
            let ed = euler_rates_from_body(&e, &w);
            e += ed * dt;
            e[2] = wrap_pi(e[2]);
        }
        (first, last)
    }

    #[test]
    fn bias_is_detected_on_its_axis() {
        let (delay, o) = fly(|_| 0.1, 1);
        let delay = delay.unwrap();
        assert!(delay < 0.2, "{delay}");
        assert_eq!(o.axis, Some(1));
        assert!((o.bias_rad_s - 0.1).abs() < 0.01, "{o:?}");
        assert!(!o.is_drift, "{o:?}");
    }

    #[test]
    fn drift_is_told_from_bias() {
        let (delay, o) = fly(|tau| 0.1 * tau, 2);
        assert!(delay.unwrap() < 0.6);
        assert_eq!(o.axis, Some(2));
        assert!(o.is_drift && (o.drift_rad_s2 - 0.1).abs() < 0.02, "{o:?}");
    }

    #[test]
    fn no_fault_no_detection() {
        let (delay, _) = fly(|_| 0.0, 0);
        assert!(delay.is_none());
    }
}
