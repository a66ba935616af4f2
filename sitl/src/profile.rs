//! Fault time profiles (seed 001): the factor `g(τ)` by which a fault's magnitude is scaled,
//! `τ = t − t_onset` (s). `g = 0` before onset for every profile.
//!
//! | profile | g(τ ≥ 0) | parameter |
//! |---|---|---|
//! | step | 1 | — |
//! | pulse (rectangular) | 1 for τ < width, then 0 | `width_s` |
//! | oscillatory | sin(ω τ) ∈ [−1, 1] | `omega_rad_s` |
//! | triangular | triangle wave 0→1→0 of period T | `period_s` |
//! | sigmoidal | 1 / (1 + e^{−ω (τ − 5/ω)}) (midpoint 5/ω after onset) | `omega_rad_s` |
//! | incipient | 1 − e^{−ω τ} (small ω: slow; large ω: a step) | `omega_rad_s` |
//! | intermittent | 1 during the first `duty` of each period, else 0 | `period_s`, `duty` |
//!
//! Faults that are either present or not (stuck, hard-over, float, gyro stuck) are present
//! while `g > 0.5`.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Profile {
    Step,
    Pulse { width_s: f64 },
    Oscillatory { omega_rad_s: f64 },
    Triangular { period_s: f64 },
    Sigmoidal { omega_rad_s: f64 },
    Incipient { omega_rad_s: f64 },
    Intermittent { period_s: f64, duty: f64 },
}

impl Default for Profile {
    fn default() -> Self {
        Profile::Step
    }
}

impl Profile {
    /// `g(τ)`; 0 for τ < 0.
    #[inline]
    pub fn value(&self, tau_s: f64) -> f64 {
        if tau_s < 0.0 {
            return 0.0;
        }
        match *self {
            Profile::Step => 1.0,
            Profile::Pulse { width_s } => {
                if tau_s < width_s {
                    1.0
                } else {
                    0.0
                }
            }
            Profile::Oscillatory { omega_rad_s } => (omega_rad_s * tau_s).sin(),
            Profile::Triangular { period_s } => {
                let ph = (tau_s / period_s).fract();
                1.0 - (2.0 * ph - 1.0).abs()
            }
            Profile::Sigmoidal { omega_rad_s } => {
                1.0 / (1.0 + (-omega_rad_s * (tau_s - 5.0 / omega_rad_s)).exp())
            }
            Profile::Incipient { omega_rad_s } => 1.0 - (-omega_rad_s * tau_s).exp(),
            Profile::Intermittent { period_s, duty } => {
                if (tau_s / period_s).fract() < duty {
                    1.0
                } else {
                    0.0
                }
            }
        }
    }

    /// Check the parameters; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("profile.{name} must be finite and > 0, got {v}"))
            }
        };
        match *self {
            Profile::Step => Ok(()),
            Profile::Pulse { width_s } => pos("width_s", width_s),
            Profile::Oscillatory { omega_rad_s }
            | Profile::Sigmoidal { omega_rad_s }
            | Profile::Incipient { omega_rad_s } => pos("omega_rad_s", omega_rad_s),
            Profile::Triangular { period_s } => pos("period_s", period_s),
            Profile::Intermittent { period_s, duty } => {
                pos("period_s", period_s)?;
                if duty.is_finite() && duty > 0.0 && duty < 1.0 {
                    Ok(())
                } else {
                    Err(format!("profile.duty must be in (0, 1), got {duty}"))
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes() {
        assert_eq!(Profile::Step.value(-1e-9), 0.0);
        assert_eq!(Profile::Step.value(0.0), 1.0);
        assert_eq!(Profile::Pulse { width_s: 1.0 }.value(0.5), 1.0);
        assert_eq!(Profile::Pulse { width_s: 1.0 }.value(1.5), 0.0);
        assert!((Profile::Triangular { period_s: 2.0 }.value(1.0) - 1.0).abs() < 1e-12);
        assert!(Profile::Triangular { period_s: 2.0 }.value(0.0).abs() < 1e-12);
        let inc = Profile::Incipient { omega_rad_s: 0.5 };
        assert!((inc.value(2.0) - (1.0 - (-1.0f64).exp())).abs() < 1e-12);
        let sig = Profile::Sigmoidal { omega_rad_s: 2.0 };
        assert!((sig.value(2.5) - 0.5).abs() < 1e-12);
        let im = Profile::Intermittent {
            period_s: 1.0,
            duty: 0.3,
        };
        assert_eq!(im.value(0.2), 1.0);
        assert_eq!(im.value(0.5), 0.0);
        assert_eq!(im.value(1.1), 1.0);
    }

    #[test]
    fn bad_parameters_named() {
        assert!(Profile::Pulse { width_s: f64::NAN }
            .validate()
            .unwrap_err()
            .contains("width_s"));
        assert!(Profile::Intermittent {
            period_s: 1.0,
            duty: 1.5
        }
        .validate()
        .unwrap_err()
        .contains("duty"));
    }
}
