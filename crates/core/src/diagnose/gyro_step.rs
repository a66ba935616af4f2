//! Rate-step test: a rate-gyro bias that sets in at once, seen as a jump of the measured rate
//! that no moment made. It needs no attitude, so it works beside an autopilot whose attitude
//! estimate integrates the same gyro (ArduPilot's and PX4's EKFs), where the attitude-based
//! [`super::gyro::GyroMonitor`] is blind and the model residual of a bias (≈ −J(y) e_i b, see
//! [`super::isolate`]) looks like a surface's offset.
//!
//! Inputs per step ([`StepIn`]): the measured rate `y` (rad/s, body FRD), the model's angular
//! acceleration over the interval `a = A(y₋) y₋ + B u + Q` at the previous rate `y₋` and this
//! interval's surface positions, and its control part `B u` (rad/s²), the signature columns
//! `d_i` of a bias on gyro axis i (rad/s² per rad/s,
//! [`super::isolate::bias_signature_columns`]), what may be judged ([`Judging`]), `dt_s`.
//! Output: [`GyroStepOut`], the bias this test holds per axis (rad/s, as the gyro reads it:
//! measured = true + b); [`GyroStep::pending`]: whether a jump is under way that may pass.
//!
//! The unexplained rate `U(t) = y(t) − y(t₀) − ∫ a dt` (rad/s) moves only with what the model
//! does not predict. A moment the model misses (a surface fault, a gust) makes `U` *bend*:
//! it acts through the inertia, so `U` grows with time. A gyro bias b makes `U` *jump* by
//! `b e_i` within the gyro's own filter time, then drift as the model, fed the biased rate,
//! mispredicts the damping: `dU/dt = d_i b`. For a jump ending at t₂ (judged when t = t₂ +
//! `after_s`), with `t₁ = t₂ − width_s`, the quiet window [t_q, t₁] of `width_s` before it,
//! and ā the mean slope of U over the `LEVEL_S` before t_q (the model's error before):
//!
//! ```text
//! jump = U(t₂) − U(t₁) − ā (t₂ − t₁)        after(τ) = U(τ) − U(t₂) − ā (τ − t₂)
//! step on axis i, b = jump_i, when
//!   |b| ≥ threshold_i,
//!   quiet: |U(t₁) − U(t_q) − ā (t₁ − t_q)|_k < threshold_k on every axis k, and
//!          COMMAND_ERROR · ‖Σ|Δ(B u)| over [t_q, t₂]‖ · (t₂ − t_q) ≤ tol · |b|,
//!   fit:   ‖jump − b e_i‖ + max over τ ∈ (t₂, t] ‖after(τ) − d_i b (τ − t₂)‖ ≤ tol · |b|
//! ```
//!
//! i.e. the rate changed by at least the threshold within `gyro_step_width_s` on one axis,
//! from a state in which neither the unexplained rate nor the commanded moment was moving,
//! and at every history entry of the `gyro_step_after_s` that followed (the test's hold time;
//! every sample at telemetry rates, every second at 250 Hz) it did what the bias predicts. A surface fault fails the fit: `after` keeps growing (the
//! measured cases: docs/measurements.md, "the rate-step test"); so does a
//! short moment pulse, whose remainder shows as a second jump. The bias held per axis is the
//! sum of the steps taken since the last reset (a bias that is removed is a step back), and is
//! cleared on an axis whose sum falls below half of `gyro_step_min_rad_s` or within the fit's
//! tolerance of the step that brought it back. A sample that is not finite restarts the
//! history; a step within `LEVEL_S` + 2 `width_s` + `after_s` of a restart cannot be judged.
//!
//! Threshold: `gyro_step_min_rad_s`; with `adapt` (`noise_adapt`, beside a real autopilot)
//! per axis max(that, `noise_k` × the learnt mean |jump| of nominal flight), learnt with the
//! residual floor's τ, rise limit and clip (see [`super::residual`]). In turbulence the jumps
//! of the rate that the model does not predict are of the order of a small bias, so the
//! threshold rises with them and a bias below it is left to the other tests: a physical
//! limit, not a tuning one.
//!
//! `width_s` covers a step that an autopilot's gyro low-pass filter spreads over two samples of
//! 20-40 ms telemetry; at 250 Hz it spans 15 samples. History: fixed ring of [`CAPACITY`]
//! entries of (t, U, Σ|Δ(B u)|), one per ≥ (LEVEL_S + 2 width + after)/[`SPAN_ENTRIES`]; no
//! allocation.

use super::scatter::{Average, LearntScale};
use crate::{Mat3, Vec3};

/// Length of the window before the step over which the model's error level ā is measured
/// (s): longer than the step and its hold, short against manoeuvres.
pub const LEVEL_S: f64 = 0.2;
/// Entries the history holds over LEVEL_S + width + after (their spacing follows).
pub const SPAN_ENTRIES: usize = 96;
/// Ring capacity (entries): SPAN_ENTRIES and room for irregular sampling.
pub const CAPACITY: usize = 128;
/// Fraction of a change of the commanded moment `B u` that the model may mispredict (the
/// ±20 % effectiveness error the residual's allowance assumes, rounded up): a rate jump that
/// comes with such a change may be that error. An autopilot's rate loop answers a gyro step
/// within the jump's window too, but with a moment change of the order of its rate gain × b
/// (ArduPlane: ≈ 1 rad/s² for 0.1 rad/s), a quarter of which over the window stays under the
/// tolerance; a mode change's command step (5-20 rad/s²) does not.
pub const COMMAND_ERROR: f64 = 0.25;

/// The test's constants (from [`super::DiagnosisParams`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroStepParams {
    pub min_rad_s: f64,
    pub width_s: f64,
    pub after_s: f64,
    pub tol: f64,
    /// Learn the nominal scatter of the jump statistic and raise the threshold to
    /// `noise_k` × its mean absolute value (`noise_adapt`, with the residual's τ, rise and
    /// clip).
    pub adapt: bool,
    pub noise_k: f64,
    pub noise_tau_s: f64,
    pub noise_rise_per_s: f64,
    pub noise_clip: f64,
}

/// One step's output.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GyroStepOut {
    /// Bias held per axis (rad/s; 0 = none).
    pub bias_rad_s: Vec3,
}

impl GyroStepOut {
    /// The axis with the largest held bias, if any.
    pub fn axis(&self) -> Option<usize> {
        let i = self.bias_rad_s.iamax();
        (self.bias_rad_s[i] != 0.0).then_some(i)
    }
}

/// A step candidate: its jump's end t₂ and start t₁ (s), bias b (rad/s) on `axis`, and its
/// misfit (off-axis jump + deviation from the predicted drift, rad/s) over the hold so far.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Candidate {
    t2: f64,
    t1: f64,
    b: f64,
    axis: usize,
    misfit: f64,
}

/// One sample's input of [`GyroStep::step`].
#[derive(Debug, Clone, Copy)]
pub struct StepIn<'a> {
    /// The measured rate (rad/s).
    pub y: &'a Vec3,
    /// The model's angular acceleration over the interval that ended at `y` (rad/s², see the
    /// module doc).
    pub accel: &'a Vec3,
    /// Its control part `B u` (rad/s²).
    pub control: &'a Vec3,
    /// The bias signature columns (rad/s² per rad/s).
    pub cols: &'a Mat3,
}

/// What a step that passes may change.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Judging {
    /// Nothing (not yet armed).
    Off,
    /// Nothing, and the scatter is learnt whatever is held (the flight-phase gate settles).
    Calibrating,
    /// Only a step that brings a held bias back towards 0 (while a fault of another element
    /// stands: a jump in its violent motion is not taken as a new gyro fault, the removal of
    /// a held one is).
    Reductions,
    /// Any step.
    All,
}

/// The rate-step test. No allocation.
#[derive(Debug, Clone)]
pub struct GyroStep {
    p: GyroStepParams,
    spacing_s: f64,
    t: [f64; CAPACITY],
    u: [Vec3; CAPACITY],
    /// Cumulative Σ |Δ(B u)| per axis (rad/s²) at each entry.
    c: [Vec3; CAPACITY],
    head: usize,
    len: usize,
    now_s: f64,
    u_now: Vec3,
    c_now: Vec3,
    prev_y: Option<Vec3>,
    prev_control: Vec3,
    /// Start of the last step judged (s): a step is judged once.
    judged_until_s: f64,
    bias: Vec3,
    /// The learnt mean |jump| per axis (rad/s).
    noise: LearntScale,
}

impl GyroStep {
    pub fn new(p: GyroStepParams) -> Self {
        Self {
            p,
            spacing_s: (LEVEL_S + 2.0 * p.width_s + p.after_s) / SPAN_ENTRIES as f64,
            t: [0.0; CAPACITY],
            u: [Vec3::zeros(); CAPACITY],
            c: [Vec3::zeros(); CAPACITY],
            head: 0,
            len: 0,
            now_s: 0.0,
            u_now: Vec3::zeros(),
            c_now: Vec3::zeros(),
            prev_y: None,
            prev_control: Vec3::zeros(),
            judged_until_s: f64::NEG_INFINITY,
            bias: Vec3::zeros(),
            noise: LearntScale::new(Average::MeanAbs),
        }
    }

    /// The rate of the previous sample (rad/s), at which the caller evaluates the model's
    /// acceleration for the next interval; None after a reset.
    pub fn prev_rate(&self) -> Option<Vec3> {
        self.prev_y
    }

    /// Forget the history and the held bias; the learnt scatter is kept (as the residual's).
    pub fn reset(&mut self) {
        *self = Self {
            noise: self.noise,
            ..Self::new(self.p)
        };
    }

    /// The jump threshold per axis in force (rad/s).
    pub fn threshold_rad_s(&self) -> Vec3 {
        if self.p.adapt {
            (self.noise.in_force() * self.p.noise_k).map(|v| v.max(self.p.min_rad_s))
        } else {
            Vec3::repeat(self.p.min_rad_s)
        }
    }

    /// Restart the history (a gap, a reset of the estimator) but keep the held bias.
    fn restart(&mut self, y: &Vec3, control: &Vec3) {
        self.len = 0;
        self.now_s = 0.0;
        self.u_now = Vec3::zeros();
        self.c_now = Vec3::zeros();
        self.prev_y = Some(*y);
        self.prev_control = *control;
        self.judged_until_s = f64::NEG_INFINITY;
        self.push_entry();
    }

    fn push_entry(&mut self) {
        self.head = (self.head + 1) % CAPACITY;
        self.t[self.head] = self.now_s;
        self.u[self.head] = self.u_now;
        self.c[self.head] = self.c_now;
        self.len = (self.len + 1).min(CAPACITY);
    }

    /// The newest entry at or before `t_s`: (time, U, cumulative command change).
    fn at(&self, t_s: f64) -> Option<(f64, Vec3, Vec3)> {
        (0..self.len)
            .map(|k| (self.head + CAPACITY - k) % CAPACITY)
            .find(|&i| self.t[i] <= t_s)
            .map(|i| (self.t[i], self.u[i], self.c[i]))
    }

    /// One sample (see [`StepIn`]) under `judging`. `dt_s` ≤ 0 restarts the history.
    pub fn step(&mut self, input: &StepIn, judging: Judging, dt_s: f64) -> GyroStepOut {
        let StepIn {
            y,
            accel,
            control,
            cols,
        } = *input;
        let calibrating = judging == Judging::Calibrating;
        let finite = |v: &Vec3| v.iter().all(|x| x.is_finite());
        if !(finite(y) && finite(accel) && finite(control)) {
            // A sample that is not a number restarts the history at the next good one.
            self.prev_y = None;
            return self.out();
        }
        let Some(prev) = self.prev_y.filter(|_| dt_s > 0.0) else {
            self.restart(y, control);
            return self.out();
        };
        self.now_s += dt_s;
        self.u_now += y - prev - accel * dt_s;
        self.c_now += (control - self.prev_control).abs();
        self.prev_y = Some(*y);
        self.prev_control = *control;
        if self.now_s - self.t[self.head] >= self.spacing_s {
            self.push_entry();
        }
        let thr = self.threshold_rad_s();
        if let Some((c, jump)) = self.candidate(self.now_s - self.p.after_s, &thr, cols) {
            // Learnt as the residual's floor is: while calibrating, or judged with nothing held
            // (not before arming, not beside another fault).
            let nominal = judging == Judging::All && self.bias == Vec3::zeros();
            if self.p.adapt && (calibrating || nominal) {
                self.learn(&jump, &thr, calibrating, dt_s);
            }
            let passes =
                c.is_some_and(|c| c.t1 > self.judged_until_s && c.misfit <= self.p.tol * c.b.abs());
            if let Some(c) = c.filter(|_| passes) {
                self.judged_until_s = c.t2;
                let i = c.axis;
                let (held, new) = (self.bias[i], self.bias[i] + c.b);
                let reduces = new.abs() < held.abs();
                if judging == Judging::All || (judging == Judging::Reductions && reduces) {
                    // A step back that removes the held bias to within the fit's tolerance
                    // (or overshoots it, where no new fault may be taken) clears it.
                    let removed = reduces
                        && (new.abs() <= self.p.tol * c.b.abs()
                            || (judging == Judging::Reductions && new * held < 0.0));
                    self.bias[i] = if removed || new.abs() < 0.5 * self.p.min_rad_s {
                        0.0
                    } else {
                        new
                    };
                }
            }
        }
        self.out()
    }

    /// Whether a step is under way that may still pass: a candidate whose jump ended within
    /// the last `after_s` and whose misfit so far is within the tolerance. The newest entry
    /// counts only with `newest` (the caller's detection began at this sample): every moment's
    /// onset looks like a jump at its newest entry, and a surface fault's fails the fit one
    /// entry later, so a declaration on the very sample of a jump waits one sample for the
    /// test, and a surface fault is declared at most one sample later. The caller asks only
    /// while it would otherwise blame a surface.
    pub fn pending(&self, cols: &Mat3, newest: bool) -> bool {
        let thr = self.threshold_rad_s();
        (0..self.len)
            .map(|k| self.t[(self.head + CAPACITY - k) % CAPACITY])
            .take_while(|&t2| t2 > self.now_s - self.p.after_s)
            .filter(|&t2| newest || t2 < self.now_s)
            .filter_map(|t2| self.candidate(t2, &thr, cols).and_then(|(c, _)| c))
            .any(|c| c.t1 > self.judged_until_s && c.misfit <= self.p.tol * c.b.abs())
    }

    fn out(&self) -> GyroStepOut {
        GyroStepOut {
            bias_rad_s: self.bias,
        }
    }

    /// The window whose jump ends at the entry at or before `t2_s`: (the candidate if its jump
    /// reaches the threshold from a quiet start, the jump vector), None without the history.
    /// "Quiet start": in the window of `width_s` before the jump the unexplained rate moved
    /// less than the threshold on every axis (a moment that already bends the rate is not a
    /// gyro step), and the commanded moment moved so little that [`COMMAND_ERROR`] of that
    /// change, acting until the jump ended, stays within the tolerance (a rate jump that
    /// follows a command step may be the model's error on it: a mode change's transient).
    fn candidate(&self, t2_s: f64, thr: &Vec3, cols: &Mat3) -> Option<(Option<Candidate>, Vec3)> {
        let p = &self.p;
        let t = self.now_s;
        let (t2, u2, c2) = self.at(t2_s)?;
        let (t1, u1, _) = self.at(t2 - p.width_s)?;
        let (tq, uq, cq) = self.at(t1 - p.width_s)?;
        let (t0, u0, _) = self.at(tq - LEVEL_S)?;
        if !(t0 < tq && tq < t1 && t1 < t2 && t2 <= t) {
            return None;
        }
        let level = (uq - u0) / (tq - t0);
        let jump = u2 - u1 - level * (t2 - t1);
        let quiet = (u1 - uq - level * (t1 - tq)).abs();
        let i = jump.iamax();
        let b = jump[i];
        let command = COMMAND_ERROR * (c2 - cq).norm() * (t2 - tq);
        if b.abs() < thr[i] || (0..3).any(|k| quiet[k] >= thr[k]) || command > p.tol * b.abs() {
            return Some((None, jump));
        }
        // The largest deviation, over the hold so far, of the unexplained rate from the drift
        // the bias predicts (every entry after t₂, and now).
        let d = cols.column(i) * b;
        let dev = |tk: f64, uk: &Vec3| (uk - u2 - level * (tk - t2) - d * (tk - t2)).norm();
        let drift = (0..self.len)
            .map(|k| (self.head + CAPACITY - k) % CAPACITY)
            .take_while(|&k| self.t[k] > t2)
            .map(|k| dev(self.t[k], &self.u[k]))
            .fold(dev(t, &self.u_now), f64::max);
        let off_axis = (jump - Vec3::ith(i, b)).norm();
        let c = Candidate {
            t2,
            t1,
            b,
            axis: i,
            misfit: off_axis + drift,
        };
        Some((Some(c), jump))
    }

    /// Learn the scatter of the jump statistic, its mean absolute value (each sample clipped
    /// at `noise_clip` × the threshold in force): the jump's tails are heavy (manoeuvre
    /// transients the model misses, of 14-33 × the mean in calm flight), which an RMS would
    /// follow. The scale in force rises at most by `noise_rise_per_s` per second except while
    /// calibrating.
    fn learn(&mut self, jump: &Vec3, thr: &Vec3, calibrating: bool, dt_s: f64) {
        let p = &self.p;
        let a = 1.0 - (-dt_s / p.noise_tau_s).exp();
        let v = jump.zip_map(thr, |x, t| x.abs().min(p.noise_clip * t));
        self.noise.add(&v, a);
        let rise = p.noise_rise_per_s.powf(dt_s);
        self.noise
            .update(calibrating, p.min_rad_s / p.noise_k, rise);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> GyroStepParams {
        GyroStepParams {
            min_rad_s: 0.05,
            width_s: 0.06,
            after_s: 0.12,
            tol: 0.5,
            adapt: false,
            noise_k: 8.0,
            noise_tau_s: 30.0,
            noise_rise_per_s: 2.0,
            noise_clip: 3.0,
        }
    }

    /// One damped axis, ṗ = lp p + m_cmd + m_fault(t), flown at `dt`: the model knows lp
    /// and the commanded moment m_cmd = cmd(t) − rate_gain y (a rate loop on the measured
    /// rate y = p + bias(t)), not m_fault. The output after each sample.
    struct Axis {
        lp: f64,
        rate_gain: f64,
        cmd: fn(f64) -> f64,
        fault: fn(f64) -> f64,
        bias: fn(f64) -> f64,
    }

    fn fly(a: &Axis, dt: f64, secs: f64) -> Vec<(f64, GyroStepOut)> {
        let mut cols = Mat3::zeros();
        cols[(0, 0)] = -a.lp;
        let mut g = GyroStep::new(params());
        let (mut p, mut t) = (0.1, 0.0);
        let e = |v: f64| Vec3::new(v, 0.0, 0.0);
        let mut y_prev = p + (a.bias)(0.0);
        let z = Vec3::zeros();
        let first = StepIn {
            y: &e(y_prev),
            accel: &z,
            control: &z,
            cols: &cols,
        };
        let mut outs = vec![(0.0, g.step(&first, Judging::All, 0.0))];
        while t < secs {
            // Exact integration over the interval with the moments held.
            let (mc, mf) = ((a.cmd)(t) - a.rate_gain * y_prev, (a.fault)(t));
            let p_inf = -(mc + mf) / a.lp;
            p = p_inf + (p - p_inf) * (a.lp * dt).exp();
            t += dt;
            let y = p + (a.bias)(t);
            let input = StepIn {
                y: &e(y),
                accel: &e(a.lp * y_prev + mc),
                control: &e(mc),
                cols: &cols,
            };
            outs.push((t, g.step(&input, Judging::All, dt)));
            y_prev = y;
        }
        outs
    }

    fn none(_: f64) -> f64 {
        0.0
    }

    fn never(outs: &[(f64, GyroStepOut)]) -> bool {
        outs.iter().all(|(_, o)| o.axis().is_none())
    }

    #[test]
    fn a_bias_step_is_held_on_its_axis_and_cleared_when_it_goes() {
        let a = Axis {
            lp: -7.5,
            rate_gain: 0.0,
            cmd: none,
            fault: none,
            bias: |t| if (2.0..4.0).contains(&t) { 0.1 } else { 0.0 },
        };
        // Alone, and under an autopilot's rate loop that answers the step at once.
        let fed_back = Axis {
            rate_gain: 10.0,
            ..a
        };
        for (a, dt) in [
            (&a, 0.004),
            (&a, 0.025),
            (&fed_back, 0.004),
            (&fed_back, 0.025),
        ] {
            let outs = fly(a, dt, 6.0);
            let first = outs
                .iter()
                .find(|(_, o)| o.axis().is_some())
                .map(|(t, _)| *t);
            let first = first.unwrap_or_else(|| panic!("dt {dt}: not detected"));
            // Within the jump's width and the hold, plus a sample.
            assert!(
                first - 2.0 < 0.06 + 0.12 + 2.0 * dt,
                "dt {dt}: after {first}"
            );
            let at3 = outs.iter().find(|(t, _)| *t >= 3.0).unwrap().1;
            assert_eq!(at3.axis(), Some(0));
            assert!((at3.bias_rad_s[0] - 0.1).abs() < 0.02, "dt {dt}: {at3:?}");
            assert_eq!(outs.last().unwrap().1.axis(), None, "dt {dt}: not cleared");
        }
    }

    #[test]
    fn a_moment_the_model_misses_is_not_a_gyro_step() {
        // A hard-over's moment (−10 rad/s²) and a short pulse (4 rad/s² for 30 ms).
        let hard_over = Axis {
            lp: -7.5,
            rate_gain: 0.0,
            cmd: none,
            fault: |t| if t >= 2.0 { -10.0 } else { 0.0 },
            bias: none,
        };
        let pulse = Axis {
            fault: |t| if (2.0..2.03).contains(&t) { 4.0 } else { 0.0 },
            ..hard_over
        };
        for dt in [0.004, 0.025] {
            assert!(never(&fly(&hard_over, dt, 4.0)), "dt {dt}: hard-over");
            assert!(never(&fly(&pulse, dt, 4.0)), "dt {dt}: pulse");
        }
    }

    /// On a weakly damped axis (where the drift test says little) a commanded moment pulse
    /// that the model gets 50 % wrong leaves a rate jump with no drift after it: the quiet
    /// command condition keeps it from being a gyro step.
    #[test]
    fn the_model_error_on_a_command_pulse_is_not_a_gyro_step() {
        let a = Axis {
            lp: -0.5,
            rate_gain: 0.0,
            cmd: |t| if (2.0..2.04).contains(&t) { 6.0 } else { 0.0 },
            fault: |t| if (2.0..2.04).contains(&t) { 3.0 } else { 0.0 },
            bias: none,
        };
        for dt in [0.004, 0.02] {
            assert!(never(&fly(&a, dt, 4.0)), "dt {dt}");
        }
    }

    #[test]
    fn a_step_below_the_threshold_is_not_held() {
        let a = Axis {
            lp: -7.5,
            rate_gain: 0.0,
            cmd: none,
            fault: none,
            bias: |t| if t >= 2.0 { 0.03 } else { 0.0 },
        };
        assert!(never(&fly(&a, 0.025, 4.0)));
    }

    #[test]
    fn no_new_bias_is_held_before_arming_while_calibrating_or_beside_another_fault() {
        for judging in [
            Judging::Off,
            Judging::Calibrating,
            Judging::Reductions,
            Judging::All,
        ] {
            let mut g = GyroStep::new(params());
            let (cols, z) = (Mat3::zeros(), Vec3::zeros());
            let mut step = |y: &Vec3, dt| {
                let input = StepIn {
                    y,
                    accel: &z,
                    control: &z,
                    cols: &cols,
                };
                g.step(&input, judging, dt)
            };
            step(&z, 0.0);
            let mut t = 0.0;
            while t < 2.0 {
                t += 0.025;
                let y = if t > 1.0 { Vec3::new(0.2, 0.0, 0.0) } else { z };
                let held = step(&y, 0.025).axis();
                if judging != Judging::All {
                    assert_eq!(held, None, "{judging:?}");
                } else if t > 1.5 {
                    // The positive control: the same step is taken when judged.
                    assert_eq!(held, Some(0), "{judging:?} at {t}");
                }
            }
        }
    }

    /// With the scatter learnt (noise_adapt), a step below 8 × the learnt mean |jump| is not
    /// taken, one above it is.
    #[test]
    fn the_learnt_scatter_raises_the_threshold() {
        let mut g = GyroStep::new(GyroStepParams {
            adapt: true,
            ..params()
        });
        let (cols, z) = (Mat3::zeros(), Vec3::zeros());
        let step = |g: &mut GyroStep, y: &Vec3, dt| {
            let input = StepIn {
                y,
                accel: &z,
                control: &z,
                cols: &cols,
            };
            g.step(&input, Judging::Calibrating, dt)
        };
        step(&mut g, &z, 0.0);
        // Calibrate on rate noise: a seeded ±0.02 rad/s square-ish sequence.
        let mut state = 7u64;
        for _ in 0..400 {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let n = ((state >> 33) as f64 / (1u64 << 31) as f64 - 0.5) * 0.04;
            step(&mut g, &Vec3::new(n, n, n), 0.025);
        }
        let thr = g.threshold_rad_s();
        assert!(thr.iter().all(|&v| v > 0.05 && v < 0.2), "{thr:?}");
        // Judged from here on: a step of half the threshold on p is not taken, one of twice
        // the threshold on q is (the noise goes on).
        let mut fly = |g: &mut GyroStep, step: Vec3| {
            for k in 0..80 {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let n = ((state >> 33) as f64 / (1u64 << 31) as f64 - 0.5) * 0.04;
                let y = Vec3::repeat(n) + if k >= 20 { step } else { z };
                let input = StepIn {
                    y: &y,
                    accel: &z,
                    control: &z,
                    cols: &cols,
                };
                g.step(&input, Judging::All, 0.025);
            }
            g.out()
        };
        let small = fly(&mut g, Vec3::new(0.5 * thr[0], 0.0, 0.0));
        assert_eq!(small.axis(), None, "{small:?}");
        let mut g2 = g.clone();
        let big = fly(&mut g2, Vec3::new(0.5 * thr[0], 2.0 * thr[1], 0.0));
        assert_eq!(big.axis(), Some(1), "{big:?}");
    }
}
