//! Signals → regressors: servo lag, the centred Savitzky–Golay smoother/differentiator and
//! the regressor matrix of the normalised model.
//!
//! Input: a [`Series`] (time s, gyro rad/s body FRD, deflections rad, airspeed m/s, density
//! kg/m³, specific force m/s² body FRD), a servo lag τ (s) and the window half width h.
//! Output: [`Regressors`]: per usable sample its time, the measured angular acceleration minus
//! the template's gyroscopic term (rad/s², body FRD) and the regressor row
//! `[s1·p, s1·q, s1·r, s2, s2·δ_1 … s2·δ_n, a_y, a_z]` with s1 = ρV/(ρ0V0), s2 = ρV²/(ρ0V0²).
//!
//! Differentiator: at every sample a quadratic is fitted by least squares to the 2h+1 samples
//! centred on it, on their actual time stamps (Savitzky–Golay on a jittered grid); its slope
//! is the derivative. Every regressor goes through the same operator applied to its running
//! integral (see [`regressors`]), so target and regressors see one smoothing kernel and stay
//! aligned; a centred window adds no delay (offline). On a uniform grid the slope of a
//! symmetric quadratic fit equals that of a straight line, an average of ẋ with a parabolic
//! kernel over ±h samples: its gain relative to an ideal differentiator falls to −3 dB at
//! ≈ 0.59·fs/(2h+1) (h = 3 at 40 Hz: ≈ 3.4 Hz; the unit test below checks it). A window that spans a gap (> 2.5 × the median step between two
//! neighbours) or an invalid sample yields no row. Servo lag: first order, exact discretisation
//! on the actual steps with the command held from one sample to the next (zero-order hold:
//! a logged command acts from its sample on), started at the first deflection. Servo delay
//! (dead time, s) before the lag: the lag is fed the held command delayed by exactly d, a
//! change falling inside a step splits that step (see [`delayed_lag`]).

use super::{Series, Template};
use crate::Vec3;

/// Regressor rows of the usable samples.
#[derive(Debug, Clone, Default)]
pub struct Regressors {
    pub time_s: Vec<f64>,
    /// Measured angular acceleration minus gyroscopic term (rad/s²), per axis.
    pub y: Vec<[f64; 3]>,
    /// Rows of `n_columns(n_surfaces)` values.
    pub rows: Vec<Vec<f64>>,
    /// Smoothed airspeed (m/s), per row.
    pub airspeed_m_s: Vec<f64>,
    /// Index of the flight each row comes from (0 for a single flight).
    pub flight: Vec<usize>,
}

impl Regressors {
    /// Number of flights the rows come from (1 + the largest flight index; 0 without rows).
    pub fn n_flights(&self) -> usize {
        self.flight.iter().max().map_or(0, |g| g + 1)
    }

    /// Append flight `flight`'s rows (their indices shift by `self.time_s.len()`).
    pub fn append(&mut self, mut other: Regressors, flight: usize) {
        other.flight.iter_mut().for_each(|f| *f = flight);
        self.time_s.append(&mut other.time_s);
        self.y.append(&mut other.y);
        self.rows.append(&mut other.rows);
        self.airspeed_m_s.append(&mut other.airspeed_m_s);
        self.flight.append(&mut other.flight);
    }
}

/// Number of regressor columns for n surfaces.
pub fn n_columns(n_surfaces: usize) -> usize {
    4 + n_surfaces + 2
}

/// Servo model of every surface: transport delay then first-order lag (both s, ≥ 0).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Servo {
    pub delay_s: f64,
    pub lag_s: f64,
}

/// Delay then first-order lag, exact for a zero-order-held command: the lag sees
/// `u(t − delay)` (the logged command held from its stamp to the next), switching inside a
/// step where a delayed command change falls; `u[0]` before the first. With `delay_s = 0` the
/// operations are those of [`lag`].
pub fn delayed_lag(time_s: &[f64], u: &[f64], servo: Servo) -> Vec<f64> {
    let d = servo.delay_s;
    if d <= 0.0 {
        return lag(time_s, u, servo.lag_s);
    }
    let n = u.len().min(time_s.len());
    let mut y = u[..n].to_vec();
    let mut j = 0; // newest command stamped ≤ (current time − d)
    let mut x = u.first().copied().unwrap_or(0.0);
    for k in 1..n {
        let mut a = time_s[k - 1];
        while j + 1 < n && time_s[j + 1] + d <= a + 1e-9 {
            j += 1;
        }
        loop {
            let next = if j + 1 < n {
                time_s[j + 1] + d
            } else {
                f64::INFINITY
            };
            let end = next.min(time_s[k]);
            x = lag_step(x, u[j], (end - a).max(0.0), servo.lag_s);
            a = end;
            if next >= time_s[k] - 1e-9 {
                break;
            }
            j += 1;
        }
        y[k] = x;
    }
    y[0] = u.first().copied().unwrap_or(0.0);
    y
}

fn lag_step(x: f64, u: f64, dt: f64, tau_s: f64) -> f64 {
    if tau_s <= 0.0 {
        return u;
    }
    x + (1.0 - (-dt / tau_s).exp()) * (u - x)
}

/// First-order lag with time constant `tau_s` (0 = none) on the actual time steps.
pub fn lag(time_s: &[f64], u: &[f64], tau_s: f64) -> Vec<f64> {
    let mut y = u.to_vec();
    if tau_s <= 0.0 {
        return y;
    }
    for k in 1..y.len() {
        let dt = (time_s[k] - time_s[k - 1]).max(0.0);
        let a = 1.0 - (-dt / tau_s).exp();
        y[k] = y[k - 1] + a * (u[k - 1] - y[k - 1]);
    }
    y
}

/// Value and slope weights of the centred quadratic fit at sample k (None near an end or a gap).
fn sg_weights(t: &[f64], k: usize, h: usize, max_step: f64) -> Option<(Vec<f64>, Vec<f64>)> {
    if k < h || k + h >= t.len() {
        return None;
    }
    let win = &t[k - h..=k + h];
    if win
        .windows(2)
        .any(|w| !(w[1] - w[0] > 0.0 && w[1] - w[0] <= max_step))
    {
        return None;
    }
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    for &tt in win {
        let d = tt - t[k];
        let v = nalgebra::Vector3::new(1.0, d, d * d);
        m += v * v.transpose();
    }
    let inv = m.try_inverse()?;
    let (mut w0, mut w1) = (Vec::with_capacity(win.len()), Vec::with_capacity(win.len()));
    for &tt in win {
        let d = tt - t[k];
        let c = inv * nalgebra::Vector3::new(1.0, d, d * d);
        w0.push(c[0]);
        w1.push(c[1]);
    }
    Some((w0, w1))
}

pub(crate) fn median_step(t: &[f64]) -> f64 {
    let mut d: Vec<f64> = t
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .collect();
    if d.is_empty() {
        return 0.0;
    }
    d.sort_by(f64::total_cmp);
    d[d.len() / 2]
}

/// Raw (unsmoothed) regressor rows and targets' gyroscopic term at every sample.
fn raw_rows(s: &Series, tpl: &Template, servo: Servo) -> (Vec<Vec<f64>>, Vec<Vec3>) {
    let lagged: Vec<Vec<f64>> = s
        .deflection_rad
        .iter()
        .map(|d| delayed_lag(&s.time_s, d, servo))
        .collect();
    let n = &tpl.normalised;
    let (v0, r0) = (n.reference_airspeed_m_s, n.reference_density_kg_m3);
    let mut rows = Vec::with_capacity(s.len());
    let mut gyro = Vec::with_capacity(s.len());
    for k in 0..s.len() {
        let (v, rho, x) = (s.airspeed_m_s[k], s.density_kg_m3[k], s.gyro_rad_s[k]);
        let (s1, s2) = (rho * v / (r0 * v0), rho * v * v / (r0 * v0 * v0));
        let mut row = Vec::with_capacity(n_columns(lagged.len()));
        row.extend([s1 * x[0], s1 * x[1], s1 * x[2], s2]);
        row.extend(lagged.iter().map(|d| s2 * d[k]));
        row.extend([s.specific_force_m_s2[k][1], s.specific_force_m_s2[k][2]]);
        rows.push(row);
        gyro.push(tpl.gyro_accel(&x));
    }
    (rows, gyro)
}

/// Running trapezoid integral of every column (the differentiator applied to it smooths the
/// column exactly as the gyro's derivative is smoothed).
fn integrate(t: &[f64], rows: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut acc = vec![0.0; rows.first().map_or(0, Vec::len)];
    let mut out = Vec::with_capacity(rows.len());
    for k in 0..rows.len() {
        if k > 0 {
            let dt = t[k] - t[k - 1];
            for (c, a) in acc.iter_mut().enumerate() {
                *a += 0.5 * dt * (rows[k][c] + rows[k - 1][c]);
            }
        }
        out.push(acc.clone());
    }
    out
}

/// Build the regressors with the servo model (delay, lag) and half window `h`.
///
/// Alignment: the target is the differentiator D applied to the gyro, D[x] ≈ K * ẋ for the
/// differentiator's implied smoothing kernel K; every regressor φ is D applied to its running
/// integral, D[∫φ] ≈ K * φ: the same kernel on both sides of the linear model, so no phase or
/// gain difference between them at any frequency (up to the trapezoid rule).
pub fn regressors(s: &Series, tpl: &Template, servo: Servo, h: usize) -> Regressors {
    let max_step = 2.5 * median_step(&s.time_s);
    let (raw, gyro) = raw_rows(s, tpl, servo);
    let gyro_rows: Vec<Vec<f64>> = gyro.iter().map(|g| vec![g[0], g[1], g[2]]).collect();
    let (int_rows, int_gyro) = (integrate(&s.time_s, &raw), integrate(&s.time_s, &gyro_rows));
    let mut out = Regressors::default();
    for k in 0..s.len() {
        let Some((w0, w1)) = sg_weights(&s.time_s, k, h, max_step) else {
            continue;
        };
        if !s.valid[k - h..=k + h].iter().all(|&v| v) {
            continue;
        }
        let dot = |f: &dyn Fn(usize) -> f64, w: &[f64]| -> f64 {
            w.iter().enumerate().map(|(m, wm)| wm * f(k - h + m)).sum()
        };
        let xd =
            Vec3::from_fn(|i, _| dot(&|j| s.gyro_rad_s[j][i], &w1) - dot(&|j| int_gyro[j][i], &w1));
        let row = (0..raw[k].len())
            .map(|c| dot(&|j| int_rows[j][c], &w1))
            .collect();
        out.time_s.push(s.time_s[k]);
        out.y.push([xd[0], xd[1], xd[2]]);
        out.rows.push(row);
        out.airspeed_m_s.push(dot(&|j| s.airspeed_m_s[j], &w0));
        out.flight.push(0);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delayed_lag_shifts_a_held_step_by_a_fraction_of_a_sample() {
        let t: Vec<f64> = (0..8).map(|k| k as f64 * 0.025).collect();
        let u = [0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0];
        // No lag, delay 1.6 samples: the step held from t2 = 0.05 s is seen from 0.09 s.
        let y = delayed_lag(
            &t,
            &u,
            Servo {
                delay_s: 0.04,
                lag_s: 0.0,
            },
        );
        assert_eq!(y[..4], [0.0; 4]);
        assert_eq!(y[4], 1.0);
        // With a lag: at t4 = 0.1 s it has run 0.01 s on the step, at t5 0.035 s.
        let tau = 0.05;
        let y = delayed_lag(
            &t,
            &u,
            Servo {
                delay_s: 0.04,
                lag_s: tau,
            },
        );
        assert!(y[3].abs() < 1e-12);
        assert!(
            (y[4] - (1.0 - (-0.01f64 / tau).exp())).abs() < 1e-9,
            "{y:?}"
        );
        assert!(
            (y[5] - (1.0 - (-0.035f64 / tau).exp())).abs() < 1e-9,
            "{y:?}"
        );
        // Zero delay: the lag alone.
        let s = Servo {
            delay_s: 0.0,
            lag_s: tau,
        };
        assert_eq!(delayed_lag(&t, &u, s), lag(&t, &u, tau));
    }

    #[test]
    fn quadratic_is_differentiated_exactly_on_jittered_times() {
        let t: Vec<f64> = (0..20)
            .map(|k| k as f64 * 0.025 + 0.002 * ((k * 7) % 3) as f64)
            .collect();
        for k in 3..17 {
            let (w0, w1) = sg_weights(&t, k, 3, 1.0).unwrap();
            let f = |x: f64| 1.0 + 2.0 * x - 3.0 * x * x;
            let v: f64 = (0..7).map(|m| w0[m] * f(t[k - 3 + m])).sum();
            let d: f64 = (0..7).map(|m| w1[m] * f(t[k - 3 + m])).sum();
            assert!((v - f(t[k])).abs() < 1e-9 && (d - (2.0 - 6.0 * t[k])).abs() < 1e-8);
        }
    }

    #[test]
    fn differentiator_is_3_db_down_near_0_59_fs_over_window() {
        let (fs, h) = (40.0, 3usize);
        let t: Vec<f64> = (0..400).map(|k| k as f64 / fs).collect();
        let gain = |f: f64| {
            let w = 2.0 * std::f64::consts::PI * f;
            let (_, w1) = sg_weights(&t, 200, h, 1.0).unwrap();
            let d: f64 = (0..=2 * h)
                .map(|m| w1[m] * (w * t[200 - h + m]).sin())
                .sum();
            d / (w * (w * t[200]).cos())
        };
        let f3 = 0.59 * fs / (2 * h + 1) as f64;
        assert!((gain(f3) - 0.7071).abs() < 0.03, "{}", gain(f3));
        assert!((gain(0.1) - 1.0).abs() < 1e-3);
    }

    #[test]
    fn lag_reaches_63_percent_after_one_time_constant() {
        let t: Vec<f64> = (0..=1000).map(|k| k as f64 * 1e-3).collect();
        let mut u = vec![1.0; t.len()];
        u[0] = 0.0;
        let y = lag(&t, &u, 0.1);
        assert_eq!(y[1], 0.0, "the command acts from its sample on");
        assert!((y[101] - (1.0 - (-1.0f64).exp())).abs() < 1e-9);
    }
}
