//! The arena's reference: gentle attitude sinusoids on all three axes.
//!
//! Input: time t (s). Output: the reference Euler angles ZYX (rad), their rates (rad/s) and
//! accelerations (rad/s²), and the body-rate reference x_r (rad/s, body FRD) with ẋ_r
//! (rad/s²) through the Euler kinematics.
//!
//! `φ_r = 0.4 sin(1.2 t)`, `θ_r = 0.1 sin(0.7 t + 0.5)`, `ψ_r = 0.2 sin(0.5 t)` (rad), so that
//! every surface is exercised (a roll-only reference leaves the rudder at 0, where a floating
//! rudder is invisible, and makes left and right ailerons indistinguishable), and the
//! elevators swing enough that a 50 % loss of effectiveness on them moves f̂ above the
//! threshold (a loss is only visible in proportion to the deflection).

use mavftc_core::control::Reference;
use mavftc_sitl::kinematics::{body_rates_dot_from_euler, body_rates_from_euler};
use mavftc_sitl::Vec3;

/// The reference attitude (rad), its rate and acceleration.
pub fn reference_euler(t: f64) -> (Vec3, Vec3, Vec3) {
    let (a1, w1) = (0.4, 1.2);
    let (a2, w2, p2) = (0.1, 0.7, 0.5);
    let (a3, w3) = (0.2, 0.5);
    (
        Vec3::new(
            a1 * (w1 * t).sin(),
            a2 * (w2 * t + p2).sin(),
            a3 * (w3 * t).sin(),
        ),
        Vec3::new(
            a1 * w1 * (w1 * t).cos(),
            a2 * w2 * (w2 * t + p2).cos(),
            a3 * w3 * (w3 * t).cos(),
        ),
        Vec3::new(
            -a1 * w1 * w1 * (w1 * t).sin(),
            -a2 * w2 * w2 * (w2 * t + p2).sin(),
            -a3 * w3 * w3 * (w3 * t).sin(),
        ),
    )
}

/// x_r and ẋ_r of [`reference_euler`].
pub fn reference(t: f64) -> Reference {
    let (e, ed, edd) = reference_euler(t);
    Reference {
        rates_rad_s: body_rates_from_euler(&e, &ed),
        rates_dot_rad_s2: body_rates_dot_from_euler(&e, &ed, &edd),
    }
}
