//! The template airframe in the normalised form (moments per unit inertia): the starting
//! point of a fit, the value of every parameter the log does not excite, and the servo map.
//!
//! Input: TOML text of the fixed schema (`name`, `[normalised]` with V0 (m/s), ρ0 (kg/m³),
//! `rate_damping_per_s` 3×3 (rows roll, pitch, yaw, body FRD; columns p, q, r),
//! `constant_rad_s2`, `specific_force_rad_s2_per_m_s2` 3×2 (per a_y, a_z m/s², body FRD),
//! optional `inertia_shape_kg_m2` [Ixx, Iyy, Izz, Ixz], optional `[normalised.sigma]`;
//! `[[surface]]` with `accel_rad_s2_per_rad` at V0, ρ0, limits, lag and `servo`). Keys outside
//! these are ignored, so a full airframe file that also carries the normalised form is a valid
//! template. Output: [`Template`]. Contract: every number finite, V0 and ρ0 > 0, at least one
//! surface, channels distinct; errors are [`IdentifyError::Template`] naming the key.

use super::IdentifyError;
use crate::airframe::{ServoCalibration, SpecificForceSource};
use crate::{Mat3, Vec3};
use serde::{Deserialize, Serialize};

/// 1-sigma standard errors of the normalised terms (same shapes).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NormalisedSigma {
    pub rate_damping_per_s: [[f64; 3]; 3],
    pub constant_rad_s2: [f64; 3],
    pub specific_force_rad_s2_per_m_s2: [[f64; 2]; 3],
}

/// The `[normalised]` section: ẋ = s2·(c0 + B δ) + s1·D x + K (a_y, a_z) + gyro(x).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Normalised {
    /// V0 (m/s): the airspeed at which the terms are given.
    pub reference_airspeed_m_s: f64,
    /// ρ0 (kg/m³).
    pub reference_density_kg_m3: f64,
    /// D (1/s): d(ẋ)/d(x) at V0, ρ0; rows roll, pitch, yaw; scales with ρV.
    pub rate_damping_per_s: [[f64; 3]; 3],
    /// c0 (rad/s²) at V0, ρ0; scales with ρV².
    pub constant_rad_s2: [f64; 3],
    /// K (rad/s² per m/s²) per body specific force (a_y, a_z); not scaled.
    pub specific_force_rad_s2_per_m_s2: [[f64; 2]; 3],
    /// What (a_y, a_z) is: the accelerometer's reading (default) or the steady-flight
    /// specific force of the attitude, gyro and airspeed (`identify.steady_specific_force`).
    #[serde(default, skip_serializing_if = "SpecificForceSource::is_accelerometer")]
    pub specific_force_source: SpecificForceSource,
    /// [Ixx, Iyy, Izz, Ixz] (kg·m², any common scale): gyroscopic term −I⁻¹(x × I x).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia_shape_kg_m2: Option<[f64; 4]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma: Option<NormalisedSigma>,
}

/// One `[[surface]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TemplateSurface {
    pub name: String,
    /// Angular acceleration (rad/s², body FRD) per rad of deflection at V0, ρ0.
    pub accel_rad_s2_per_rad: [f64; 3],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_accel_rad_s2_per_rad: Option<[f64; 3]>,
    pub limit_rad: f64,
    pub rate_limit_rad_s: f64,
    /// First-order servo lag τ (s); used when the lag is not fitted.
    pub lag_s: f64,
    /// Servo transport delay (s), before the lag; used when the delay is not fitted.
    #[serde(default)]
    pub delay_s: f64,
    pub servo: ServoCalibration,
}

/// A template airframe (normalised form).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Template {
    pub name: String,
    pub normalised: Normalised,
    #[serde(rename = "surface")]
    pub surfaces: Vec<TemplateSurface>,
}

fn bad(key: impl Into<String>, reason: impl Into<String>) -> IdentifyError {
    IdentifyError::Template {
        key: key.into(),
        reason: reason.into(),
    }
}

impl Template {
    /// Parse and check TOML text.
    pub fn from_toml_str(text: &str) -> Result<Self, IdentifyError> {
        let t: Template = toml::from_str(text).map_err(|e| bad("-", e.to_string()))?;
        t.check()?;
        Ok(t)
    }

    fn check(&self) -> Result<(), IdentifyError> {
        let n = &self.normalised;
        for (k, v) in [
            (
                "normalised.reference_airspeed_m_s",
                n.reference_airspeed_m_s,
            ),
            (
                "normalised.reference_density_kg_m3",
                n.reference_density_kg_m3,
            ),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(k, format!("must be finite and > 0, got {v}")));
            }
        }
        let all = n
            .rate_damping_per_s
            .iter()
            .flatten()
            .chain(&n.constant_rad_s2);
        let all = all.chain(n.specific_force_rad_s2_per_m_s2.iter().flatten());
        if all
            .chain(n.inertia_shape_kg_m2.iter().flatten())
            .any(|v| !v.is_finite())
        {
            return Err(bad("normalised", "every number must be finite"));
        }
        if self.surfaces.is_empty() {
            return Err(bad("surface", "at least one surface is needed"));
        }
        for (i, s) in self.surfaces.iter().enumerate() {
            let k = |f: &str| format!("surface[{i}] ({}).{f}", s.name);
            if s.accel_rad_s2_per_rad.iter().any(|v| !v.is_finite()) {
                return Err(bad(k("accel_rad_s2_per_rad"), "must be finite"));
            }
            if !(s.lag_s.is_finite() && s.lag_s >= 0.0) {
                return Err(bad(k("lag_s"), "must be finite and >= 0"));
            }
            if !(s.delay_s.is_finite() && (0.0..=crate::airframe::MAX_DELAY_S).contains(&s.delay_s))
            {
                return Err(bad(k("delay_s"), "must be finite, 0..=0.25 s"));
            }
            let c = &s.servo;
            if !(c.min_us < c.trim_us && c.trim_us < c.max_us && c.max_deflection_rad > 0.0) {
                return Err(bad(
                    k("servo"),
                    "need min_us < trim_us < max_us, max_deflection_rad > 0",
                ));
            }
            if self.surfaces[..i]
                .iter()
                .any(|o| o.servo.channel == c.channel)
            {
                return Err(bad(k("servo.channel"), "channel used by another surface"));
            }
        }
        Ok(())
    }

    /// Surface effectiveness row i (axis) over the surfaces.
    pub fn b_row(&self, axis: usize) -> Vec<f64> {
        self.surfaces
            .iter()
            .map(|s| s.accel_rad_s2_per_rad[axis])
            .collect()
    }

    /// Gyroscopic angular acceleration −I⁻¹(x × I x) (rad/s², body FRD) for the body rate x
    /// (rad/s); zero when no inertia shape is given or it is singular. I = [[Ixx,0,Ixz],
    /// [0,Iyy,0],[Ixz,0,Izz]], as `Airframe::inertia`.
    pub fn gyro_accel(&self, x: &Vec3) -> Vec3 {
        let Some([ixx, iyy, izz, ixz]) = self.normalised.inertia_shape_kg_m2 else {
            return Vec3::zeros();
        };
        let i = Mat3::new(ixx, 0.0, ixz, 0.0, iyy, 0.0, ixz, 0.0, izz);
        match i.try_inverse() {
            Some(inv) => -(inv * x.cross(&(i * x))),
            None => Vec3::zeros(),
        }
    }
}
