//! Reference trajectories used by more than one part of mavftc (the companion's scripted
//! reference, the SITL's autopilot, the paper reproduction and the arena).
//!
//! Output: the body-rate reference x_r (rad/s, body FRD) and its derivative ẋ_r (rad/s²) at
//! time `t` (s), computed from an Euler-angle profile (rad) through seed 000 eq. 2.

/// Seed 000 §5's attitude profile.
pub mod cao2019 {
    use crate::control::Reference;
    use crate::kinematics::{body_rates_dot_from_euler, body_rates_from_euler};
    use crate::Vec3;

    /// The §5 reference: Euler angles (rad), their rates and accelerations.
    pub fn reference_euler(t: f64) -> (Vec3, Vec3, Vec3) {
        let ex = (-t).exp();
        (
            Vec3::new(t.sin(), 0.5 * (1.0 - ex), t.cos()),
            Vec3::new(t.cos(), 0.5 * ex, -t.sin()),
            Vec3::new(-t.sin(), -0.5 * ex, -t.cos()),
        )
    }

    /// x_r and ẋ_r at t.
    pub fn reference(t: f64) -> Reference {
        let (e, ed, edd) = reference_euler(t);
        Reference {
            rates_rad_s: body_rates_from_euler(&e, &ed),
            rates_dot_rad_s2: body_rates_dot_from_euler(&e, &ed, &edd),
        }
    }
}
