//! Seeded, band-limited, bounded disturbance `r(t)` (rad/s², body FRD) and Gaussian noise.
//!
//! `r_i(t) = Σ_k a_ik sin(2π f_ik t + φ_ik)`, `k = 1..M`, with frequencies drawn uniformly in
//! `[f_lo, f_hi]` (Hz), phases uniform, and positive amplitudes normalised so that
//! `Σ_k a_ik = σ/√3` for every axis. Hence `|r_i| ≤ σ/√3` and `‖r‖ ≤ σ` at every instant,
//! as seed 000 assumes (`‖r‖ ≤ σ`). The oscillators are advanced by exact rotation, so the
//! per-step cost is a few multiplications and the signal is identical for the same seed
//! and step sequence.

use crate::Vec3;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

/// Most sinusoids per axis.
pub const MAX_COMPONENTS: usize = 16;

/// Disturbance parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceConfig {
    /// Bound σ on ‖r‖ (rad/s²); 0 disables the disturbance.
    pub sigma_rad_s2: f64,
    /// Lowest component frequency (Hz).
    pub band_lo_hz: f64,
    /// Highest component frequency (Hz).
    pub band_hi_hz: f64,
    /// Sinusoids per axis (1..=16).
    pub components: usize,
}

impl Default for DisturbanceConfig {
    fn default() -> Self {
        Self {
            sigma_rad_s2: 0.5,
            band_lo_hz: 0.5,
            band_hi_hz: 5.0,
            components: 6,
        }
    }
}

impl DisturbanceConfig {
    pub fn validate(&self) -> Result<(), String> {
        if !(self.sigma_rad_s2.is_finite() && self.sigma_rad_s2 >= 0.0) {
            return Err(format!(
                "sigma_rad_s2 must be finite and >= 0, got {}",
                self.sigma_rad_s2
            ));
        }
        if !(self.band_lo_hz.is_finite()
            && self.band_lo_hz > 0.0
            && self.band_hi_hz.is_finite()
            && self.band_hi_hz >= self.band_lo_hz)
        {
            return Err(format!(
                "need 0 < band_lo_hz <= band_hi_hz, got {}..{}",
                self.band_lo_hz, self.band_hi_hz
            ));
        }
        if self.components == 0 || self.components > MAX_COMPONENTS {
            return Err(format!(
                "components must be 1..={MAX_COMPONENTS}, got {}",
                self.components
            ));
        }
        Ok(())
    }
}

#[derive(Debug, Clone, Copy, Default)]
struct Osc {
    amp: f64,
    omega_rad_s: f64,
    sin: f64,
    cos: f64,
    rot_cos: f64,
    rot_sin: f64,
}

/// The disturbance generator; `value()` is r at the current time, `advance(dt)` moves on.
#[derive(Debug, Clone)]
pub struct Disturbance {
    osc: [[Osc; MAX_COMPONENTS]; 3],
    n: usize,
    rot_dt_s: f64,
    steps: u64,
}

impl Disturbance {
    /// A disturbance with the given parameters and seed (validate the config first).
    pub fn new(cfg: &DisturbanceConfig, seed: u64) -> Self {
        let mut rng = StdRng::seed_from_u64(seed ^ 0x6469_7374_7572_6221);
        let n = cfg.components.clamp(1, MAX_COMPONENTS);
        let mut osc = [[Osc::default(); MAX_COMPONENTS]; 3];
        for axis in osc.iter_mut() {
            let mut total = 0.0;
            for o in axis.iter_mut().take(n) {
                let f = rng.gen_range(cfg.band_lo_hz..=cfg.band_hi_hz);
                let ph = rng.gen_range(0.0..std::f64::consts::TAU);
                o.amp = rng.gen_range(0.2..1.0);
                total += o.amp;
                o.omega_rad_s = std::f64::consts::TAU * f;
                (o.sin, o.cos) = ph.sin_cos();
            }
            let scale = cfg.sigma_rad_s2 / 3f64.sqrt() / total;
            for o in axis.iter_mut().take(n) {
                o.amp *= scale;
            }
        }
        Self {
            osc,
            n,
            rot_dt_s: f64::NAN,
            steps: 0,
        }
    }

    /// r at the current time (rad/s²).
    #[inline]
    pub fn value(&self) -> Vec3 {
        let mut r = Vec3::zeros();
        for (i, axis) in self.osc.iter().enumerate() {
            r[i] = axis[..self.n].iter().map(|o| o.amp * o.sin).sum();
        }
        r
    }

    /// Advance by `dt_s` (s). Rotations are recomputed only when `dt_s` changes.
    #[inline]
    pub fn advance(&mut self, dt_s: f64) {
        if dt_s != self.rot_dt_s {
            for axis in self.osc.iter_mut() {
                for o in axis[..self.n].iter_mut() {
                    (o.rot_sin, o.rot_cos) = (o.omega_rad_s * dt_s).sin_cos();
                }
            }
            self.rot_dt_s = dt_s;
        }
        self.steps += 1;
        let renorm = self.steps % 4096 == 0;
        for axis in self.osc.iter_mut() {
            for o in axis[..self.n].iter_mut() {
                let s = o.sin * o.rot_cos + o.cos * o.rot_sin;
                let c = o.cos * o.rot_cos - o.sin * o.rot_sin;
                if renorm {
                    let k = 1.0 / (s * s + c * c).sqrt();
                    (o.sin, o.cos) = (s * k, c * k);
                } else {
                    (o.sin, o.cos) = (s, c);
                }
            }
        }
    }
}

pub use mavftc_core::noise::gauss;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounded_by_sigma_and_seeded() {
        let cfg = DisturbanceConfig::default();
        let mut a = Disturbance::new(&cfg, 1);
        let mut b = Disturbance::new(&cfg, 1);
        let mut c = Disturbance::new(&cfg, 2);
        let mut max = 0.0f64;
        let mut differs = false;
        for _ in 0..100_000 {
            let ra = a.value();
            max = max.max(ra.norm());
            assert_eq!(ra, b.value());
            differs |= ra != c.value();
            a.advance(1e-3);
            b.advance(1e-3);
            c.advance(1e-3);
        }
        assert!(max <= cfg.sigma_rad_s2 + 1e-12, "{max}");
        assert!(max > 0.1);
        assert!(differs);
    }

    #[test]
    fn rotation_matches_closed_form() {
        let cfg = DisturbanceConfig {
            components: 1,
            ..Default::default()
        };
        let mut d = Disturbance::new(&cfg, 3);
        let o = d.osc[0][0];
        let ph = o.sin.atan2(o.cos);
        for _ in 0..20_000 {
            d.advance(1e-3);
        }
        let expect = o.amp * (o.omega_rad_s * 20.0 + ph).sin();
        assert!((d.value()[0] - expect).abs() < 1e-9);
    }

    #[test]
    fn gauss_moments() {
        let mut rng = StdRng::seed_from_u64(9);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| gauss(&mut rng)).collect();
        let m = xs.iter().sum::<f64>() / n as f64;
        let v = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n as f64;
        assert!(m.abs() < 0.01 && (v - 1.0).abs() < 0.02, "{m} {v}");
    }
}
