//! Control allocation: turn a virtual command `v` (rad/s², body FRD) into surface
//! deflections `u` (rad) with `B u ≈ v`, within per-surface bounds.
//!
//! The effectiveness `B` (rad/s² per rad) is an input, separate from the algorithm (as in
//! PX4's control_allocator), so a diagnosed fault changes `B` or the bounds, not the code:
//! a stuck surface gets `lo = hi = stuck angle`, a lost one a zero column.
//! Algorithms: [`pinv`] (B⁺ then clip; redistributed pseudo-inverse; roll/pitch before yaw);
//! any further allocator implements the same trait.

pub mod pinv;

use crate::{SurfaceVec, Vec3};

/// Per-surface bounds (rad) for this step (position limits ∩ rate-reachable range).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceBounds {
    pub lo_rad: SurfaceVec,
    pub hi_rad: SurfaceVec,
}

impl SurfaceBounds {
    /// No bounds (ideal actuators).
    pub fn unbounded() -> Self {
        Self {
            lo_rad: SurfaceVec::from_element(f64::NEG_INFINITY),
            hi_rad: SurfaceVec::from_element(f64::INFINITY),
        }
    }

    /// Position limits ±`limit_rad` intersected with what the rate limit reaches from
    /// `previous_rad` within `dt_s`.
    pub fn from_limits(
        limit_rad: &SurfaceVec,
        rate_rad_s: &SurfaceVec,
        previous_rad: &SurfaceVec,
        dt_s: f64,
    ) -> Self {
        let mut b = Self::unbounded();
        for i in 0..limit_rad.len() {
            let reach = rate_rad_s[i] * dt_s;
            b.lo_rad[i] = (-limit_rad[i])
                .max(previous_rad[i] - reach)
                .min(limit_rad[i]);
            b.hi_rad[i] = limit_rad[i].min(previous_rad[i] + reach).max(-limit_rad[i]);
        }
        b
    }
}

/// Result of one allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Allocation {
    /// Surface commands (rad).
    pub u_rad: SurfaceVec,
    /// B u (rad/s²).
    pub achieved_rad_s2: Vec3,
    /// v − B u (rad/s²).
    pub unattained_rad_s2: Vec3,
    /// Whether any surface sits at a bound.
    pub saturated: bool,
}

/// The allocation seam. Must not allocate.
pub trait Allocator: Send {
    fn name(&self) -> &'static str;
    fn allocate(
        &mut self,
        v_rad_s2: &Vec3,
        b: &crate::Effectiveness,
        bounds: &SurfaceBounds,
    ) -> Allocation;
}
