//! Plants that are not the model: an airframe perturbed independently, derivative by
//! derivative, for the simulator to fly while the observer keeps the nominal airframe.
//!
//! Input: the nominal (dimensional) airframe, a level m ∈ [0, 0.9) and a seed. Output: the
//! perturbed airframe (same units and frames as the input) and the per-surface backlash
//! widths (rad). Every factor is `1 + m·u` with `u` uniform in [−1, 1], drawn independently
//! from the seeded RNG in a fixed order:
//! - aerodynamic derivatives `cl_beta, cl_p, cl_r, cm_alpha, cm_q, cn_beta, cn_r`: each by its
//!   own factor; constant moments `cl_0, cm_0, cn_0` offset by `m · OFFSET_COEFF · u`;
//! - every surface's control derivatives `[cl, cm, cn]`: each component by its own factor,
//!   plus a cross-coupling on every component of `m · CROSS_COUPLING · u` times the column's
//!   largest angular acceleration (coefficients weighed by [`accel_per_coeff`]: span or chord
//!   over the axis's inertia), so a column of B changes direction by a bounded angle, not just
//!   length (a rudder gains some roll and pitch);
//! - inertias `Ixx, Iyy, Izz, Ixz` each by its own factor, plus an Ixz offset
//!   `m · IXZ_OFFSET · √(Ixx Izz) · u` (the product of inertia is poorly known);
//! - servos: lag and rate limit each by its own factor, a dead time `m · MAX_EXTRA_DELAY_S ·
//!   (u+1)/2` added, and a backlash of width `m · MAX_BACKLASH_RAD · (u+1)/2` after the
//!   servo (a command deadband is a separate choice, not drawn here:
//!   `Simulator::set_deadband`, a suite's `servo_deadband_rad`).
//!
//! The perturbed airframe is re-validated. For a valid airframe and m < 0.9 every factor is
//! positive and Ixz is clamped to `Ixz² ≤ Ixx Izz / 2`, so the draw is valid
//! (`every_draw_is_a_valid_airframe`); an error names the check that failed.

use crate::{Airframe, AirframeError, SurfaceVec, MAX_SURFACES};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Constant-moment coefficient offset per unit level.
pub const OFFSET_COEFF: f64 = 0.01;
/// Cross-coupling added to each control-derivative component, as a fraction of the column's
/// largest component, per unit level.
pub const CROSS_COUPLING: f64 = 0.25;
/// Ixz offset as a fraction of √(Ixx Izz) per unit level.
pub const IXZ_OFFSET: f64 = 0.05;
/// Largest servo dead time added per unit level (s).
pub const MAX_EXTRA_DELAY_S: f64 = 0.02;
/// Largest backlash width per unit level (rad).
pub const MAX_BACKLASH_RAD: f64 = 0.01;

/// A perturbed plant.
#[derive(Debug, Clone)]
pub struct Perturbed {
    pub airframe: Airframe,
    /// Backlash width per surface (rad; 0 = none).
    pub backlash_rad: SurfaceVec,
}

struct Draw(StdRng, f64);

impl Draw {
    /// `1 + m·u`.
    fn factor(&mut self) -> f64 {
        1.0 + self.1 * self.0.gen_range(-1.0..=1.0)
    }
    /// `m·u`.
    fn signed(&mut self) -> f64 {
        self.1 * self.0.gen_range(-1.0..=1.0)
    }
    /// `m·(u+1)/2` ∈ [0, m].
    fn unsigned(&mut self) -> f64 {
        self.1 * self.0.gen_range(0.0..=1.0)
    }
}

/// Perturb `af` at level `m` with `seed` (module doc).
pub fn perturb(af: &Airframe, m: f64, seed: u64) -> Result<Perturbed, AirframeError> {
    let mut out = af.clone();
    let mut backlash_rad = SurfaceVec::zeros();
    if m <= 0.0 {
        return Ok(Perturbed {
            airframe: out,
            backlash_rad,
        });
    }
    let mut d = Draw(StdRng::seed_from_u64(seed ^ 0x7065_7274_7572_6221), m);
    if let Some(a) = out.aero.as_mut() {
        for c in [
            &mut a.cl_beta,
            &mut a.cl_p,
            &mut a.cl_r,
            &mut a.cm_alpha,
            &mut a.cm_q,
            &mut a.cn_beta,
            &mut a.cn_r,
        ] {
            *c *= d.factor();
        }
        for c in [&mut a.cl_0, &mut a.cm_0, &mut a.cn_0] {
            *c += OFFSET_COEFF * d.signed();
        }
    }
    if let Some(i) = out.mass.as_mut() {
        i.ixx_kg_m2 *= d.factor();
        i.iyy_kg_m2 *= d.factor();
        i.izz_kg_m2 *= d.factor();
        // Kept inside Ixz² ≤ Ixx Izz / 2, so the inertia stays positive definite at any level.
        let lim = (0.5 * i.ixx_kg_m2 * i.izz_kg_m2).sqrt();
        i.ixz_kg_m2 = (i.ixz_kg_m2 * d.factor()
            + IXZ_OFFSET * (i.ixx_kg_m2 * i.izz_kg_m2).sqrt() * d.signed())
        .clamp(-lim, lim);
    }
    let k = accel_per_coeff(af);
    for (j, s) in out.surfaces.iter_mut().enumerate().take(MAX_SURFACES) {
        let c = [s.cl_per_rad, s.cm_per_rad, s.cn_per_rad].map(|x| x.unwrap_or(0.0));
        // The cross-coupling is sized in angular acceleration (the column of B), not in
        // coefficients: a yaw coefficient acts on the span and Izz, a pitch one on the chord
        // and Iyy.
        let big = (0..3).fold(0.0f64, |a, i| a.max((c[i] * k[i]).abs()));
        let mut p = [0.0; 3];
        for i in 0..3 {
            p[i] = c[i] * d.factor() + CROSS_COUPLING * big / k[i] * d.signed();
        }
        [s.cl_per_rad, s.cm_per_rad, s.cn_per_rad] = p.map(Some);
        s.lag_s *= d.factor();
        s.rate_limit_rad_s *= d.factor();
        s.delay_s += MAX_EXTRA_DELAY_S * d.unsigned();
        backlash_rad[j] = MAX_BACKLASH_RAD * d.unsigned();
    }
    out.name = format!("{} (perturbed m={m}, seed {seed})", af.name);
    out.revalidate()?;
    Ok(Perturbed {
        airframe: out,
        backlash_rad,
    })
}

/// Angular acceleration per unit moment coefficient on each axis, up to the common q̄S:
/// `[b/Ixx, c/Iyy, b/Izz]` (principal inertias; 1 on every axis without mass or geometry).
pub fn accel_per_coeff(af: &Airframe) -> [f64; 3] {
    match (af.mass.as_ref(), af.geometry.as_ref()) {
        (Some(m), Some(g)) => [
            g.wing_span_m / m.ixx_kg_m2,
            g.mean_chord_m / m.iyy_kg_m2,
            g.wing_span_m / m.izz_kg_m2,
        ],
        _ => [1.0; 3],
    }
}

/// Mechanical backlash (free play) after the servo: the output moves only when the input has
/// taken up the play, `|in − out| > w/2`, then follows at `in ∓ w/2`.
#[derive(Debug, Clone, Copy)]
pub struct Backlash {
    width_rad: SurfaceVec,
    out_rad: SurfaceVec,
}

impl Backlash {
    pub fn new(width_rad: SurfaceVec) -> Self {
        Self {
            width_rad,
            out_rad: SurfaceVec::zeros(),
        }
    }

    /// Whether any surface has play.
    pub fn any(&self) -> bool {
        self.width_rad.iter().any(|&w| w > 0.0)
    }

    /// Start with the output at `pos` (no play taken up).
    pub fn reset(&mut self, pos: &SurfaceVec) {
        self.out_rad = *pos;
    }

    /// The output for servo positions `pos` (rad).
    #[inline]
    pub fn step(&mut self, pos: &SurfaceVec) -> SurfaceVec {
        for i in 0..MAX_SURFACES {
            let h = 0.5 * self.width_rad[i];
            let e = pos[i] - self.out_rad[i];
            if e > h {
                self.out_rad[i] = pos[i] - h;
            } else if e < -h {
                self.out_rad[i] = pos[i] + h;
            }
        }
        self.out_rad
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn angle(a: [f64; 3], b: [f64; 3]) -> f64 {
        let dot: f64 = (0..3).map(|k| a[k] * b[k]).sum();
        let n = |v: [f64; 3]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        (dot / (n(a) * n(b))).clamp(-1.0, 1.0).acos()
    }

    /// Surface j's column of B up to q̄S (angular acceleration per rad), with the nominal
    /// airframe's weights.
    fn col(af: &Airframe, nominal: &Airframe, j: usize) -> [f64; 3] {
        let s = &af.surfaces[j];
        let k = accel_per_coeff(nominal);
        let c = [s.cl_per_rad, s.cm_per_rad, s.cn_per_rad].map(|x| x.unwrap_or(0.0));
        [c[0] * k[0], c[1] * k[1], c[2] * k[2]]
    }

    /// B's columns turn: the rudder (pure yaw in the model) gains roll and pitch; the angle
    /// is bounded by the drawn cross-coupling (≤ atan(√2·m·κ/(1−m)) for a single-axis column,
    /// measured in angular acceleration).
    #[test]
    fn control_columns_change_direction_within_the_level() {
        let af = Airframe::cao2019();
        let m = 0.2;
        let bound = (2f64.sqrt() * m * CROSS_COUPLING / (1.0 - m)).atan();
        let mut largest = 0.0f64;
        for seed in 0..50 {
            let p = perturb(&af, m, seed).unwrap().airframe;
            let a = angle(col(&af, &af, 4), col(&p, &af, 4));
            assert!(a <= bound + 1e-12, "seed {seed}: {a} > {bound}");
            largest = largest.max(a);
            for j in 0..af.surfaces.len() {
                let (n, q) = (col(&af, &af, j), col(&p, &af, j));
                for k in 0..3 {
                    assert!(
                        q[k] != n[k],
                        "seed {seed} surface {j} component {k} unchanged"
                    );
                }
            }
        }
        assert!(
            largest > 0.5 * bound,
            "draws reach the bound: {largest} vs {bound}"
        );
    }

    #[test]
    fn deterministic_unequal_and_zero_level_is_identity() {
        let af = Airframe::cao2019();
        let a = perturb(&af, 0.2, 9).unwrap();
        let b = perturb(&af, 0.2, 9).unwrap();
        assert_eq!(a.airframe, b.airframe);
        let (n, p) = (af.mass.unwrap(), a.airframe.mass.unwrap());
        let r = [
            p.ixx_kg_m2 / n.ixx_kg_m2,
            p.iyy_kg_m2 / n.iyy_kg_m2,
            p.izz_kg_m2 / n.izz_kg_m2,
        ];
        assert!(r[0] != r[1] && r[1] != r[2], "unequal inertia errors {r:?}");
        assert!(p.ixz_kg_m2 != n.ixz_kg_m2);
        assert_eq!(perturb(&af, 0.0, 9).unwrap().airframe, af);
        assert_ne!(perturb(&af, 0.2, 10).unwrap().airframe, a.airframe);
    }

    #[test]
    fn every_draw_is_a_valid_airframe() {
        let af = Airframe::cao2019();
        for seed in 0..2000 {
            for m in [0.1, 0.5, 0.89] {
                assert!(perturb(&af, m, seed).is_ok(), "seed {seed} level {m}");
            }
        }
    }

    #[test]
    fn backlash_takes_up_the_play_then_follows() {
        let mut w = SurfaceVec::zeros();
        w[0] = 0.02;
        let mut b = Backlash::new(w);
        let mut x = SurfaceVec::zeros();
        x[0] = 0.005;
        assert_eq!(b.step(&x)[0], 0.0, "inside the play");
        x[0] = 0.03;
        assert!((b.step(&x)[0] - 0.02).abs() < 1e-15);
        x[0] = 0.015;
        assert!((b.step(&x)[0] - 0.02).abs() < 1e-15, "reversal: play again");
        x[0] = 0.0;
        assert!((b.step(&x)[0] - 0.01).abs() < 1e-15);
    }
}
