//! Surface actuators: per-surface position limit (rad), rate limit (rad/s) and first-order
//! lag (s), or ideal (the output is the command, no limit), as seed 000 assumes.
//!
//! Input: commanded deflections (rad); output: positions (rad), one step of `dt_s` later
//! (the lag is discretised exactly, `1 − e^{−dt/τ}`; the rate limit then clips the change).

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
}

impl ActuatorBank {
    pub fn new(af: &Airframe, model: ActuatorModel) -> Self {
        let mut limit_rad = SurfaceVec::zeros();
        let mut rate_rad_s = SurfaceVec::zeros();
        let mut lag_s = SurfaceVec::zeros();
        for (i, s) in af.surfaces.iter().enumerate().take(MAX_SURFACES) {
            limit_rad[i] = s.limit_rad;
            rate_rad_s[i] = s.rate_limit_rad_s;
            lag_s[i] = s.lag_s;
        }
        Self {
            model,
            n: af.n_surfaces(),
            limit_rad,
            rate_rad_s,
            lag_s,
            alpha: SurfaceVec::zeros(),
            alpha_dt_s: f64::NAN,
            pos_rad: SurfaceVec::zeros(),
        }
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
    pub fn set_positions(&mut self, pos: &SurfaceVec) {
        self.pos_rad = *pos;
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
                for i in 0..self.n {
                    let lim = self.limit_rad[i];
                    let target = cmd[i].clamp(-lim, lim);
                    let max_step = self.rate_rad_s[i] * dt_s;
                    let d = (self.alpha[i] * (target - self.pos_rad[i])).clamp(-max_step, max_step);
                    self.pos_rad[i] = (self.pos_rad[i] + d).clamp(-lim, lim);
                }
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

    #[test]
    fn ideal_is_identity() {
        let af = Airframe::cao2019();
        let mut a = ActuatorBank::new(&af, ActuatorModel::Ideal);
        let mut cmd = SurfaceVec::zeros();
        cmd[2] = 3.0;
        assert_eq!(a.step(&cmd, 1e-3)[2], 3.0);
    }
}
