//! Surface actuators: per-surface transport delay (dead time, s), position limit (rad), rate
//! limit (rad/s) and first-order lag (s), or ideal (the output is the command, no limit, no
//! delay), as seed 000 assumes.
//!
//! Input: commanded deflections (rad); output: positions (rad), one step of `dt_s` later
//! (the lag is discretised exactly, `1 − e^{−dt/τ}`; the rate limit then clips the change).
//!
//! Delay: the bank keeps its own time, advanced by the `dt_s` of every [`ActuatorBank::step`].
//! Each command is stamped with the bank time at which it is given; the lag stage of surface i
//! is fed the newest stored command whose stamp is ≤ now − `delay_s[i]` (1 ns tolerance), or,
//! before any such command, the oldest stored one. The history is a fixed ring of
//! [`DELAY_CAPACITY`] commands held inline (no allocation after construction, none in
//! `step`): at 250 Hz it spans 0.252 s, enough for the airframe's 0.25 s maximum delay. A
//! delay longer than the ring spans (capacity × dt) is served the oldest command kept, i.e.
//! the effective delay saturates at (capacity − 1) × dt. A bank whose delays are all 0 never
//! touches the ring: its float operations are those of a bank without delay.
//! [`ActuatorBank::set_positions`] and [`ActuatorBank::reset`] clear the history.

use crate::{Airframe, SurfaceVec, MAX_SURFACES};

/// Actuator behaviour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ActuatorModel {
    /// Position = command, no limits (the paper).
    Ideal,
    /// The airframe file's limits, rate limits and lags.
    #[default]
    Real,
}

/// Commands kept for the transport delay (a 0.25 s delay at 250 Hz; see the module doc).
pub const DELAY_CAPACITY: usize = 64;

/// Fixed ring of stamped commands (oldest overwritten when full).
#[derive(Debug, Clone)]
struct History {
    t_s: [f64; DELAY_CAPACITY],
    cmd: [SurfaceVec; DELAY_CAPACITY],
    /// Index of the next write.
    head: usize,
    len: usize,
}

impl History {
    fn new() -> Self {
        Self {
            t_s: [0.0; DELAY_CAPACITY],
            cmd: [SurfaceVec::zeros(); DELAY_CAPACITY],
            head: 0,
            len: 0,
        }
    }

    fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
    }

    fn push(&mut self, t_s: f64, cmd: &SurfaceVec) {
        self.t_s[self.head] = t_s;
        self.cmd[self.head] = *cmd;
        self.head = (self.head + 1) % DELAY_CAPACITY;
        self.len = (self.len + 1).min(DELAY_CAPACITY);
    }

    /// Surface `i` of the newest command stamped ≤ `until_s` (1 ns tolerance), else of the
    /// oldest one kept. Requires at least one push.
    fn at(&self, i: usize, until_s: f64) -> f64 {
        let mut idx = (self.head + DELAY_CAPACITY - 1) % DELAY_CAPACITY;
        for _ in 0..self.len {
            if self.t_s[idx] <= until_s + 1e-9 {
                return self.cmd[idx][i];
            }
            idx = (idx + DELAY_CAPACITY - 1) % DELAY_CAPACITY;
        }
        self.cmd[(idx + 1) % DELAY_CAPACITY][i]
    }
}

#[derive(Debug, Clone)]
pub struct ActuatorBank {
    model: ActuatorModel,
    n: usize,
    limit_rad: SurfaceVec,
    rate_rad_s: SurfaceVec,
    lag_s: SurfaceVec,
    alpha: SurfaceVec,
    alpha_dt_s: f64,
    pos_rad: SurfaceVec,
    delay_s: SurfaceVec,
    /// Any delay > 0 (else the ring is never used).
    delayed: bool,
    /// Bank time (s): the sum of the `dt_s` stepped since construction or reset.
    now_s: f64,
    history: History,
}

impl ActuatorBank {
    pub fn new(af: &Airframe, model: ActuatorModel) -> Self {
        let mut limit_rad = SurfaceVec::zeros();
        let mut rate_rad_s = SurfaceVec::zeros();
        let mut lag_s = SurfaceVec::zeros();
        let mut delay_s = SurfaceVec::zeros();
        for (i, s) in af.surfaces.iter().enumerate().take(MAX_SURFACES) {
            limit_rad[i] = s.limit_rad;
            rate_rad_s[i] = s.rate_limit_rad_s;
            lag_s[i] = s.lag_s;
            delay_s[i] = s.delay_s;
        }
        let delayed = model == ActuatorModel::Real && delay_s.iter().any(|&d| d > 0.0);
        Self {
            model,
            n: af.n_surfaces(),
            limit_rad,
            rate_rad_s,
            lag_s,
            alpha: SurfaceVec::zeros(),
            alpha_dt_s: f64::NAN,
            pos_rad: SurfaceVec::zeros(),
            delay_s,
            delayed,
            now_s: 0.0,
            history: History::new(),
        }
    }

    /// Transport delays (s); 0 for an ideal bank.
    pub fn delays_s(&self) -> SurfaceVec {
        match self.model {
            ActuatorModel::Ideal => SurfaceVec::zeros(),
            ActuatorModel::Real => self.delay_s,
        }
    }

    /// Clear the command history and the bank time (positions kept).
    pub fn reset(&mut self) {
        self.history.clear();
        self.now_s = 0.0;
    }

    pub fn model(&self) -> ActuatorModel {
        self.model
    }

    /// Position limits (rad); +∞ for an ideal bank.
    pub fn limits_rad(&self) -> SurfaceVec {
        match self.model {
            ActuatorModel::Ideal => SurfaceVec::from_element(f64::INFINITY),
            ActuatorModel::Real => self.limit_rad,
        }
    }

    /// Rate limits (rad/s); +∞ for an ideal bank.
    pub fn rate_limits_rad_s(&self) -> SurfaceVec {
        match self.model {
            ActuatorModel::Ideal => SurfaceVec::from_element(f64::INFINITY),
            ActuatorModel::Real => self.rate_rad_s,
        }
    }

    /// Current positions (rad).
    pub fn positions(&self) -> &SurfaceVec {
        &self.pos_rad
    }

    /// Overwrite positions (used for stuck and floating surfaces).
    /// Also clears the delay history (the next commands start a new one).
    pub fn set_positions(&mut self, pos: &SurfaceVec) {
        self.pos_rad = *pos;
        self.reset();
    }

    /// Advance by `dt_s` towards `cmd` (rad); returns the new positions.
    #[inline]
    pub fn step(&mut self, cmd: &SurfaceVec, dt_s: f64) -> SurfaceVec {
        match self.model {
            ActuatorModel::Ideal => {
                for i in 0..self.n {
                    self.pos_rad[i] = cmd[i];
                }
            }
            ActuatorModel::Real => {
                if dt_s != self.alpha_dt_s {
                    for i in 0..self.n {
                        self.alpha[i] = if self.lag_s[i] > 0.0 {
                            1.0 - (-dt_s / self.lag_s[i]).exp()
                        } else {
                            1.0
                        };
                    }
                    self.alpha_dt_s = dt_s;
                }
                if self.delayed {
                    self.history.push(self.now_s, cmd);
                }
                for i in 0..self.n {
                    let lim = self.limit_rad[i];
                    let c = if self.delayed && self.delay_s[i] > 0.0 {
                        self.history.at(i, self.now_s - self.delay_s[i])
                    } else {
                        cmd[i]
                    };
                    let target = c.clamp(-lim, lim);
                    let max_step = self.rate_rad_s[i] * dt_s;
                    let d = (self.alpha[i] * (target - self.pos_rad[i])).clamp(-max_step, max_step);
                    self.pos_rad[i] = (self.pos_rad[i] + d).clamp(-lim, lim);
                }
                self.now_s += dt_s;
            }
        }
        self.pos_rad
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn real_actuator_respects_rate_and_position_limits() {
        let af = Airframe::cao2019();
        let mut a = ActuatorBank::new(&af, ActuatorModel::Real);
        let cmd = SurfaceVec::from_element(10.0);
        let mut prev = 0.0;
        for _ in 0..1000 {
            let p = a.step(&cmd, 1e-3)[0];
            assert!(p - prev <= 5.2359878e-3 + 1e-12);
            prev = p;
        }
        assert!((prev - 0.4363323).abs() < 1e-9);
    }

    #[test]
    fn lag_time_constant() {
        let af = Airframe::cao2019();
        let mut a = ActuatorBank::new(&af, ActuatorModel::Real);
        let cmd = SurfaceVec::from_element(0.001); // small: no rate limiting
        let mut p = 0.0;
        for _ in 0..20 {
            p = a.step(&cmd, 1e-3)[0];
        }
        assert!((p / 0.001 - (1.0 - (-1.0f64).exp())).abs() < 1e-9);
    }

    fn delayed(delay_s: f64) -> ActuatorBank {
        let mut af = Airframe::cao2019();
        for s in &mut af.surfaces {
            s.lag_s = 0.0;
            s.rate_limit_rad_s = 1e9;
            s.delay_s = delay_s;
        }
        ActuatorBank::new(&af, ActuatorModel::Real)
    }

    #[test]
    fn delay_feeds_the_command_of_delay_ago() {
        let mut a = delayed(0.04);
        let dt = 0.01;
        let mut out = Vec::new();
        for k in 0..10 {
            let cmd = SurfaceVec::from_element(if k >= 2 { 0.1 } else { 0.0 });
            out.push(a.step(&cmd, dt)[0]);
        }
        // step at k=2 (t=0.02 s) appears at k=6 (t=0.06 s)
        assert_eq!(&out[..6], &[0.0; 6]);
        assert!((out[6] - 0.1).abs() < 1e-12, "{out:?}");
        a.set_positions(&SurfaceVec::zeros());
        // history cleared: before any old-enough command, the oldest (this one) is used
        assert!((a.step(&SurfaceVec::from_element(0.2), dt)[0] - 0.2).abs() < 1e-12);
    }

    #[test]
    fn delay_beyond_capacity_saturates_at_the_oldest() {
        let mut a = delayed(0.25);
        let dt = 1e-3; // ring spans 64 ms < 0.25 s
        let mut p = 0.0;
        for k in 0..200 {
            let cmd = SurfaceVec::from_element(k as f64 * 1e-4);
            p = a.step(&cmd, dt)[0];
        }
        assert!((p - (199 - (DELAY_CAPACITY - 1)) as f64 * 1e-4).abs() < 1e-12);
    }

    #[test]
    fn an_undelayed_surface_is_bit_identical_beside_a_delayed_one() {
        let af = Airframe::cao2019();
        let mut a = ActuatorBank::new(&af, ActuatorModel::Real);
        let mut af2 = Airframe::cao2019();
        af2.surfaces[1].delay_s = 0.02;
        let mut c = ActuatorBank::new(&af2, ActuatorModel::Real);
        for k in 0..300 {
            let cmd = SurfaceVec::from_element((k as f64 * 0.05).sin() * 0.3);
            let (pa, pc) = (a.step(&cmd, 1e-3), c.step(&cmd, 1e-3));
            assert_eq!(pa[0].to_bits(), pc[0].to_bits());
        }
    }

    #[test]
    fn ideal_is_identity() {
        let af = Airframe::cao2019();
        let mut a = ActuatorBank::new(&af, ActuatorModel::Ideal);
        let mut cmd = SurfaceVec::zeros();
        cmd[2] = 3.0;
        assert_eq!(a.step(&cmd, 1e-3)[2], 3.0);
    }
}
