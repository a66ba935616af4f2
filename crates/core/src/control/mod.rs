//! Controllers: one trait; [`ftc`] holds seed 000's robust FTC (eq. 23/25) and its
//! contrast controller (eq. 30).
//!
//! Input per step: the [`Reference`] body rates and their derivative (rad/s, rad/s²; body
//! FRD), the measured rates `y` (rad/s), the estimator's [`Estimate`], `dt_s`, and what the
//! allocator could not attain at the previous step (rad/s², for anti-windup).
//! Output: [`ControlTerms`], whose `virtual_rad_s2` is the angular acceleration to be
//! produced by the surfaces (`B u = v`), handed to an allocator.

pub mod ftc;

use crate::estimate::Estimate;
use crate::Vec3;

/// The reference to follow.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reference {
    /// Reference body rates x_r (rad/s, FRD).
    pub rates_rad_s: Vec3,
    /// Their time derivative ẋ_r (rad/s²).
    pub rates_dot_rad_s2: Vec3,
}

/// The controller's output and its parts, for telemetry.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlTerms {
    /// Virtual command v = B u (rad/s²).
    pub virtual_rad_s2: Vec3,
    /// Fault compensation −E f̂ included in v (rad/s²).
    pub compensation_rad_s2: Vec3,
    /// Robust term −E u_rc included in v (rad/s²).
    pub robust_rad_s2: Vec3,
    /// Tracking error e = y − x_r (rad/s).
    pub error_rad_s: Vec3,
}

/// The controller seam. `step` must not allocate and must not read a clock.
pub trait Controller: Send {
    fn name(&self) -> &'static str;
    fn reset(&mut self);
    fn step(
        &mut self,
        r: &Reference,
        y_rad_s: &Vec3,
        est: &Estimate,
        dt_s: f64,
        unattained_rad_s2: &Vec3,
    ) -> ControlTerms;
}
