//! Attitude kinematics: Euler ZYX angles (roll φ, pitch θ, yaw ψ; rad) and body rates
//! (rad/s, body FRD), seed 000 eq. 2, with its first time derivative; and the unit-quaternion
//! propagation (body → NED) the simulator uses so that it has no Euler singularity; and the
//! specific force (m/s², body FRD) that steady flight along the body x axis implies, for links
//! that send no accelerometer.

use crate::Vec3;
use nalgebra::UnitQuaternion;

/// Body rates from Euler angles and their rates (seed 000 eq. 2).
#[inline]
pub fn body_rates_from_euler(euler_rad: &Vec3, euler_dot_rad_s: &Vec3) -> Vec3 {
    let (sphi, cphi) = euler_rad[0].sin_cos();
    let (sth, cth) = euler_rad[1].sin_cos();
    let (pd, td, yd) = (euler_dot_rad_s[0], euler_dot_rad_s[1], euler_dot_rad_s[2]);
    Vec3::new(
        pd - yd * sth,
        td * cphi + yd * sphi * cth,
        -td * sphi + yd * cphi * cth,
    )
}

/// Time derivative of [`body_rates_from_euler`] (rad/s²), given the Euler accelerations.
#[inline]
pub fn body_rates_dot_from_euler(euler_rad: &Vec3, euler_dot: &Vec3, euler_ddot: &Vec3) -> Vec3 {
    let (sphi, cphi) = euler_rad[0].sin_cos();
    let (sth, cth) = euler_rad[1].sin_cos();
    let (phid, thd, psid) = (euler_dot[0], euler_dot[1], euler_dot[2]);
    let (phidd, thdd, psidd) = (euler_ddot[0], euler_ddot[1], euler_ddot[2]);
    Vec3::new(
        phidd - psidd * sth - psid * cth * thd,
        thdd * cphi - thd * sphi * phid
            + psidd * sphi * cth
            + psid * (cphi * phid * cth - sphi * sth * thd),
        -thdd * sphi - thd * cphi * phid
            + psidd * cphi * cth
            + psid * (-sphi * phid * cth - cphi * sth * thd),
    )
}

/// Euler-angle rates from body rates (inverse of eq. 2); singular at θ = ±90°.
#[inline]
pub fn euler_rates_from_body(euler_rad: &Vec3, rates_rad_s: &Vec3) -> Vec3 {
    let (sphi, cphi) = euler_rad[0].sin_cos();
    let (sth, cth) = euler_rad[1].sin_cos();
    let (p, q, r) = (rates_rad_s[0], rates_rad_s[1], rates_rad_s[2]);
    let qr = q * sphi + r * cphi;
    Vec3::new(p + qr * sth / cth, q * cphi - r * sphi, qr / cth)
}

/// Attitude (body → NED) from Euler ZYX angles (rad).
pub fn quat_from_euler(euler_rad: &Vec3) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(euler_rad[0], euler_rad[1], euler_rad[2])
}

/// Euler ZYX angles (rad) of an attitude.
pub fn euler_from_quat(q: &UnitQuaternion<f64>) -> Vec3 {
    let (r, p, y) = q.euler_angles();
    Vec3::new(r, p, y)
}

/// Propagate an attitude by a constant body rate over `dt_s` (exact for constant rate).
#[inline]
pub fn propagate(q: &UnitQuaternion<f64>, rates_rad_s: &Vec3, dt_s: f64) -> UnitQuaternion<f64> {
    let half = rates_rad_s * (0.5 * dt_s);
    let th2 = half.norm_squared();
    // exp of a pure quaternion; sin(θ)/θ by its series below 1e-4 rad (error < 1e-17).
    let (c, k) = if th2 < 1e-8 {
        (1.0 - th2 / 2.0 + th2 * th2 / 24.0, 1.0 - th2 / 6.0)
    } else {
        let th = th2.sqrt();
        let (s, c) = th.sin_cos();
        (c, s / th)
    };
    let dq = nalgebra::Quaternion::new(c, k * half[0], k * half[1], k * half[2]);
    UnitQuaternion::new_normalize(q.into_inner() * dq)
}

/// Standard gravity (m/s²).
pub const STANDARD_GRAVITY_M_S2: f64 = 9.80665;

/// Specific force (m/s², body FRD: what an accelerometer at the centre of gravity reads) of a
/// vehicle flying along its body x axis at `airspeed_m_s` with no wind gradient, at attitude
/// `euler_rad` (ZYX; yaw unused) and body rates `rates_rad_s`:
///
/// ```text
/// f = ω × (V, 0, 0) − R_nbᵀ (0, 0, g) = ( g sinθ,  rV − g sinφ cosθ,  −qV − g cosφ cosθ )
/// ```
///
/// It assumes α = β = 0 and a steady velocity (no u̇, v̇, ẇ), so it holds the load factor of a
/// turn or a pull-up (a level turn at bank φ: f = (0, 0, −g / cos φ)) but not the side force
/// of a sideslip or a gust's vertical acceleration. The x component is what a steady speed
/// implies (thrust less drag balancing gravity's share along x).
#[inline]
pub fn steady_flight_specific_force(
    euler_rad: &Vec3,
    rates_rad_s: &Vec3,
    airspeed_m_s: f64,
) -> Vec3 {
    let (sphi, cphi) = euler_rad[0].sin_cos();
    let (sth, cth) = euler_rad[1].sin_cos();
    let g = STANDARD_GRAVITY_M_S2;
    let v = airspeed_m_s;
    Vec3::new(
        g * sth,
        rates_rad_s[2] * v - g * sphi * cth,
        -rates_rad_s[1] * v - g * cphi * cth,
    )
}

/// Wrap an angle to (−π, π].
#[inline]
pub fn wrap_pi(a: f64) -> f64 {
    let w =
        (a + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
    if w <= -std::f64::consts::PI {
        w + 2.0 * std::f64::consts::PI
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steady_flight_specific_force_of_level_flight_a_level_turn_and_a_climb() {
        let g = STANDARD_GRAVITY_M_S2;
        let v = 20.0;
        let level = steady_flight_specific_force(&Vec3::zeros(), &Vec3::zeros(), v);
        assert!((level - Vec3::new(0.0, 0.0, -g)).norm() < 1e-12);
        // Coordinated level turn at 45° bank: ψ̇ = g tan φ / V, ω = ψ̇ (0, sin φ, cos φ).
        let phi: f64 = 45f64.to_radians();
        let psid = g * phi.tan() / v;
        let e = Vec3::new(phi, 0.0, 1.0);
        let w = body_rates_from_euler(&e, &Vec3::new(0.0, 0.0, psid));
        let f = steady_flight_specific_force(&e, &w, v);
        assert!(
            f[1].abs() < 1e-12,
            "a coordinated turn has no side force: {f}"
        );
        assert!(
            (f[2] + g / phi.cos()).abs() < 1e-12,
            "load factor 1/cos φ: {f}"
        );
        // Steady straight climb at 10°: gravity's share on x and z, nothing else.
        let th: f64 = 10f64.to_radians();
        let f = steady_flight_specific_force(&Vec3::new(0.0, th, 0.0), &Vec3::zeros(), v);
        assert!((f - Vec3::new(g * th.sin(), 0.0, -g * th.cos())).norm() < 1e-12);
    }

    #[test]
    fn euler_rates_round_trip() {
        let e = Vec3::new(0.3, -0.4, 1.2);
        let ed = Vec3::new(0.5, -0.2, 0.9);
        let w = body_rates_from_euler(&e, &ed);
        assert!((euler_rates_from_body(&e, &w) - ed).norm() < 1e-12);
    }

    #[test]
    fn derivative_matches_finite_difference() {
        let traj = |t: f64| {
            (
                Vec3::new(t.sin(), 0.5 * (1.0 - (-t).exp()), t.cos()),
                Vec3::new(t.cos(), 0.5 * (-t).exp(), -t.sin()),
                Vec3::new(-t.sin(), -0.5 * (-t).exp(), -t.cos()),
            )
        };
        let t = 0.7;
        let h = 1e-6;
        let (e, ed, edd) = traj(t);
        let (ep, edp, _) = traj(t + h);
        let (em, edm, _) = traj(t - h);
        let fd = (body_rates_from_euler(&ep, &edp) - body_rates_from_euler(&em, &edm)) / (2.0 * h);
        assert!((body_rates_dot_from_euler(&e, &ed, &edd) - fd).norm() < 1e-7);
    }

    #[test]
    fn quaternion_propagation_follows_euler_kinematics() {
        let mut q = quat_from_euler(&Vec3::new(0.1, 0.2, 0.3));
        let w = Vec3::new(0.3, -0.2, 0.5);
        let mut e = euler_from_quat(&q);
        let dt = 1e-4;
        for _ in 0..10_000 {
            q = propagate(&q, &w, dt);
            // RK2 on the Euler ODE for comparison.
            let k1 = euler_rates_from_body(&e, &w);
            let k2 = euler_rates_from_body(&(e + k1 * dt), &w);
            e += (k1 + k2) * (dt / 2.0);
        }
        let eq = euler_from_quat(&q);
        assert!((eq - e).norm() < 1e-6, "{eq} vs {e}");
    }

    #[test]
    fn propagation_matches_scaled_axis_exponential() {
        let q = quat_from_euler(&Vec3::new(0.1, 0.2, 0.3));
        for w in [
            Vec3::new(0.3, -0.2, 0.5),
            Vec3::new(1e-6, 0.0, 2e-6),
            Vec3::new(20.0, 0.0, 0.0),
        ] {
            let a = propagate(&q, &w, 1e-3);
            let b = q * UnitQuaternion::from_scaled_axis(w * 1e-3);
            assert!(a.angle_to(&b) < 1e-12);
            assert!((a.norm() - 1.0).abs() < 1e-14);
        }
    }

    #[test]
    fn wrap() {
        assert!((wrap_pi(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_pi(-0.5) + 0.5).abs() < 1e-15);
    }
}
