//! Pseudo-inverse allocation.
//!
//! Inputs: the virtual command `v` (rad/s², body FRD), the effectiveness `B` (rad/s² per rad,
//! 3 × [`MAX_SURFACES`]; a zero column is an absent or lost surface) and the per-surface
//! bounds (rad). Output: an [`Allocation`]: deflections `u` (rad) within the bounds, the
//! achieved `B u` and the unattained `v − B u` (rad/s²). No allocation.
//!
//! `B⁺ = Bᵀ (B Bᵀ)⁻¹` (Moore-Penrose for a full-row-rank 3×m `B`; a tiny Tikhonov term
//! keeps it defined when a fault removes an axis' authority). [`PseudoInverse`] clips the
//! result to the bounds. [`Redistributed`] (redistributed pseudo-inverse) fixes the surfaces
//! that hit a bound and re-allocates the remaining demand over the free ones, at most `m`
//! rounds, so saturation of one surface is made up by the others where they can.

use super::{Allocation, Allocator, SurfaceBounds};
use crate::{Effectiveness, Mat3, SurfaceVec, Vec3, MAX_SURFACES};

/// Weighted minimum-norm solution of `B_free u = v` over the surfaces with `free[i]`.
#[inline]
fn min_norm(b: &Effectiveness, free: &[bool; MAX_SURFACES], v: &Vec3) -> SurfaceVec {
    let mut bf = *b;
    for (j, &f) in free.iter().enumerate() {
        if !f {
            bf.column_mut(j).fill(0.0);
        }
    }
    let g: Mat3 = bf * bf.transpose();
    let eps = 1e-12 * (1.0 + g.trace());
    let g_inv = (g + Mat3::identity() * eps)
        .try_inverse()
        .unwrap_or_else(Mat3::zeros);
    bf.transpose() * (g_inv * v)
}

fn finish(u: SurfaceVec, b: &Effectiveness, v: &Vec3, bounds: &SurfaceBounds) -> Allocation {
    let achieved = b * u;
    let saturated = (0..MAX_SURFACES).any(|i| {
        b.column(i).norm() > 0.0 && (u[i] <= bounds.lo_rad[i] || u[i] >= bounds.hi_rad[i])
    });
    Allocation {
        u_rad: u,
        achieved_rad_s2: achieved,
        unattained_rad_s2: v - achieved,
        saturated,
    }
}

/// `u = clip(B⁺ v)`.
#[derive(Debug, Clone, Default)]
pub struct PseudoInverse;

impl Allocator for PseudoInverse {
    fn name(&self) -> &'static str {
        "pinv"
    }

    fn allocate(&mut self, v: &Vec3, b: &Effectiveness, bounds: &SurfaceBounds) -> Allocation {
        let free = [true; MAX_SURFACES];
        let mut u = min_norm(b, &free, v);
        for i in 0..MAX_SURFACES {
            u[i] = u[i].clamp(bounds.lo_rad[i], bounds.hi_rad[i]);
        }
        finish(u, b, v, bounds)
    }
}

/// Redistributed pseudo-inverse.
#[derive(Debug, Clone, Default)]
pub struct Redistributed;

impl Allocator for Redistributed {
    fn name(&self) -> &'static str {
        "redistributed"
    }

    fn allocate(&mut self, v: &Vec3, b: &Effectiveness, bounds: &SurfaceBounds) -> Allocation {
        redistribute(v, b, bounds)
    }
}

/// Relative unattained demand below which an allocation counts as attained.
const ATTAINED_TOL: f64 = 1e-6;

fn attained(a: &Allocation, v: &Vec3) -> bool {
    a.unattained_rad_s2.norm() <= ATTAINED_TOL * (1.0 + v.norm())
}

/// Redistributed pseudo-inverse with yaw last: when the whole demand cannot be attained, the
/// roll and pitch demands are kept and the yaw demand is scaled down to the largest
/// attainable fraction (bisection, 12 halvings: 0.02 % resolution); if roll and pitch alone
/// cannot be attained, they are scaled together (direction kept) and yaw is dropped. The
/// attainable set is convex (the image of a box under B), so each scan is a bisection.
/// Attitude (roll/pitch) authority thus has priority over yaw, as PX4's allocator does.
#[derive(Debug, Clone, Default)]
pub struct Prioritised;

impl Allocator for Prioritised {
    fn name(&self) -> &'static str {
        "prioritised"
    }

    fn allocate(&mut self, v: &Vec3, b: &Effectiveness, bounds: &SurfaceBounds) -> Allocation {
        let full = redistribute(v, b, bounds);
        if attained(&full, v) {
            return full;
        }
        let scaled = |s_rp: f64, s_y: f64| Vec3::new(v[0] * s_rp, v[1] * s_rp, v[2] * s_y);
        let bisect = |f: &dyn Fn(f64) -> Vec3| {
            let (mut lo, mut hi) = (0.0, 1.0);
            for _ in 0..12 {
                let mid = 0.5 * (lo + hi);
                let w = f(mid);
                if attained(&redistribute(&w, b, bounds), &w) {
                    lo = mid
                } else {
                    hi = mid
                }
            }
            lo
        };
        let rp = scaled(1.0, 0.0);
        let out = if attained(&redistribute(&rp, b, bounds), &rp) {
            let s = bisect(&|s| scaled(1.0, s));
            redistribute(&scaled(1.0, s), b, bounds)
        } else {
            let s = bisect(&|s| scaled(s, 0.0));
            redistribute(&scaled(s, 0.0), b, bounds)
        };
        // Report against the original demand.
        let achieved = b * out.u_rad;
        Allocation {
            achieved_rad_s2: achieved,
            unattained_rad_s2: v - achieved,
            saturated: true,
            ..out
        }
    }
}

fn redistribute(v: &Vec3, b: &Effectiveness, bounds: &SurfaceBounds) -> Allocation {
    {
        let mut free = [true; MAX_SURFACES];
        let mut u = SurfaceVec::zeros();
        // Surfaces with no effect or a fixed position are not free.
        for i in 0..MAX_SURFACES {
            if b.column(i).norm() == 0.0 {
                free[i] = false;
            } else if bounds.lo_rad[i] >= bounds.hi_rad[i] {
                free[i] = false;
                u[i] = bounds.lo_rad[i];
            }
        }
        for _ in 0..MAX_SURFACES {
            let rest = v - b * u;
            let du = min_norm(b, &free, &rest);
            let mut any = false;
            for i in 0..MAX_SURFACES {
                if !free[i] {
                    continue;
                }
                let ui = u[i] + du[i];
                if ui < bounds.lo_rad[i] || ui > bounds.hi_rad[i] {
                    u[i] = ui.clamp(bounds.lo_rad[i], bounds.hi_rad[i]);
                    free[i] = false;
                    any = true;
                } else {
                    u[i] = ui;
                }
            }
            if !any || !free.iter().any(|&f| f) {
                break;
            }
        }
        finish(u, b, v, bounds)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ControlModel;
    use crate::Airframe;

    fn b() -> Effectiveness {
        *ControlModel::from_airframe(&Airframe::cao2019()).b()
    }

    #[test]
    fn unbounded_allocation_is_exact_and_minimum_norm() {
        let v = Vec3::new(1.0, -2.0, 0.5);
        let a = PseudoInverse.allocate(&v, &b(), &SurfaceBounds::unbounded());
        assert!(a.unattained_rad_s2.norm() < 1e-9);
        // Moore-Penrose: u lies in the row space of B (u = Bᵀ z).
        let bb = b();
        let z = (bb * bb.transpose()).try_inverse().unwrap() * v;
        assert!((a.u_rad - bb.transpose() * z).norm() < 1e-9);
        let r = Redistributed.allocate(&v, &bb, &SurfaceBounds::unbounded());
        assert!((r.u_rad - a.u_rad).norm() < 1e-9);
    }

    #[test]
    fn redistribution_recovers_what_clipping_loses() {
        let bb = b();
        let lim = SurfaceVec::from_element(0.4363);
        let bounds = SurfaceBounds {
            lo_rad: -lim,
            hi_rad: lim,
        };
        // Pitch demand that saturates the elevators under B⁺ but not when ailerons help.
        let v = Vec3::new(0.0, 2.0, 0.0);
        let clip = PseudoInverse.allocate(&v, &bb, &bounds);
        let red = Redistributed.allocate(&v, &bb, &bounds);
        assert!(red.unattained_rad_s2.norm() <= clip.unattained_rad_s2.norm() + 1e-12);
        for i in 0..5 {
            assert!(red.u_rad[i].abs() <= 0.4363 + 1e-12);
        }
    }

    #[test]
    fn prioritised_keeps_roll_and_pitch_when_yaw_is_unattainable() {
        let bb = b();
        let lim = SurfaceVec::from_element(0.4363);
        let bounds = SurfaceBounds {
            lo_rad: -lim,
            hi_rad: lim,
        };
        let v = Vec3::new(1.0, 0.5, 3.0); // yaw far beyond the rudder's authority
        let a = Prioritised.allocate(&v, &bb, &bounds);
        assert!(
            a.unattained_rad_s2[0].abs() < 1e-3 && a.unattained_rad_s2[1].abs() < 1e-3,
            "{}",
            a.unattained_rad_s2
        );
        assert!(a.achieved_rad_s2[2] > 0.3);
        let r = Redistributed.allocate(&v, &bb, &bounds);
        assert!(
            r.unattained_rad_s2[0].abs() + r.unattained_rad_s2[1].abs()
                > a.unattained_rad_s2[0].abs() + a.unattained_rad_s2[1].abs()
        );
    }

    #[test]
    fn stuck_surface_stays_put() {
        let bb = b();
        let mut bounds = SurfaceBounds::unbounded();
        bounds.lo_rad[4] = 0.1;
        bounds.hi_rad[4] = 0.1;
        let a = Redistributed.allocate(&Vec3::new(0.3, 0.1, 0.0), &bb, &bounds);
        assert_eq!(a.u_rad[4], 0.1);
    }
}
