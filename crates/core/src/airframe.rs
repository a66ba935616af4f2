//! Airframe description, loaded from a TOML file and validated once at start-up.
//!
//! Units are in the key names (`_kg`, `_kg_m2`, `_m`, `_m2`, `_kg_m3`, `_m_s`, `_rad`,
//! `_rad_s`, `_s`, `_us`). Aerodynamic derivatives are dimensionless, per rad (control and
//! flow angles) or per unit of the normalised rate `p̃ = b p / (2 V)` etc., as in seed 000
//! eq. 5. Axes are body FRD; a positive surface deflection is whatever sign the airframe's
//! coefficients assume (seed 000: δa1 left aileron, δa2 right aileron, δe1/δe2 elevators,
//! δr rudder).
//!
//! Two forms, exactly one per file (refused otherwise, naming the keys):
//! - **dimensional**: `[mass]`, `[geometry]`, `[flight]`, `[aero]` and per surface
//!   `cl_per_rad`/`cm_per_rad`/`cn_per_rad` (seed 000's data; the built-in simulator needs it);
//! - **normalised** ([`normalised`]): `[normalised]` (moments per unit inertia, rad/s², at a
//!   reference airspeed and density) and per surface `accel_rad_s2_per_rad`; `[flight]` is
//!   optional there. [`Airframe::form`] says which; [`Airframe::dimensional`] is the checked
//!   view of the dimensional data.
//!
//! Every value is checked (finite, positive where physical, inertia positive definite and
//! invertible, limits ordered) and an error names the key and the file.

pub mod normalised;

pub use normalised::{Dimensional, Form, Normalised, NormalisedSigma, SpecificForceSource};

use crate::MAX_SURFACES;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The seed-000 airframe (Table 1 of Cao, Tang & Zhang 2019), shipped in `sitl/airframes/`.
pub const CAO2019_TOML: &str = include_str!("../../../sitl/airframes/cao2019.toml");

/// Why an airframe was refused.
#[derive(Debug, thiserror::Error)]
pub enum AirframeError {
    #[error("cannot read airframe file {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("airframe file {path}: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("airframe file {path}: key `{key}`: {reason}")]
    Invalid {
        path: PathBuf,
        key: String,
        reason: String,
    },
    /// A dimensional airframe was needed (the built-in simulator's plant) but this one is in
    /// the normalised form.
    #[error(
        "airframe `{name}` is in the normalised form ([normalised], accel_rad_s2_per_rad): the \
         built-in simulator needs the dimensional form ([mass], [geometry], [flight], [aero], \
         cl/cm/cn_per_rad per surface)"
    )]
    NotDimensional { name: String },
}

/// Mass properties. Inertia about body FRD axes; the product `ixz` enters as printed in
/// seed 000 eq. 4 (`I = [[Ixx, 0, Ixz], [0, Iyy, 0], [Ixz, 0, Izz]]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mass {
    /// Vehicle mass (kg); not used by the attitude model, kept for completeness.
    pub mass_kg: f64,
    pub ixx_kg_m2: f64,
    pub iyy_kg_m2: f64,
    pub izz_kg_m2: f64,
    pub ixz_kg_m2: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Geometry {
    /// Wing span b (m).
    pub wing_span_m: f64,
    /// Mean aerodynamic chord c (m).
    pub mean_chord_m: f64,
    /// Wing reference area S (m²).
    pub wing_area_m2: f64,
}

/// Flight condition: the attitude-only model holds these constant (seed 000: α, β exogenous).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Flight {
    /// Air density ρ (kg/m³).
    pub air_density_kg_m3: f64,
    /// True airspeed V_T (m/s).
    pub airspeed_m_s: f64,
    /// Angle of attack α (rad), trim value.
    pub alpha_rad: f64,
    /// Sideslip β (rad), trim value.
    pub beta_rad: f64,
}

/// Stability derivatives (dimensionless) of seed 000 eq. 5, plus the constant rolling and
/// yawing moment coefficients `cl_0`, `cn_0` (default 0; e.g. propeller torque, rigging).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Aero {
    /// Constant rolling-moment coefficient C_l0 (default 0).
    #[serde(default)]
    pub cl_0: f64,
    pub cl_beta: f64,
    pub cl_p: f64,
    pub cl_r: f64,
    /// C_M1 of eq. 5 (not given in Table 1; 0 by default).
    pub cm_0: f64,
    pub cm_alpha: f64,
    pub cm_q: f64,
    /// Constant yawing-moment coefficient C_n0 (default 0).
    #[serde(default)]
    pub cn_0: f64,
    pub cn_beta: f64,
    pub cn_r: f64,
}

/// Highest servo output channel the companion reads: SERVO_OUTPUT_RAW port 0 carries channels
/// 1..=16 (servo9..16 in its MAVLink 2 extension); channels 17..=32 would come in separate
/// port-1 messages with their own timestamps, which are not read, so an airframe naming one
/// is refused at load rather than flown with that surface silently at 0.
pub const MAX_SERVO_CHANNEL: u8 = 16;

/// Mapping of a surface to an autopilot output channel (SERVO_OUTPUT_RAW), used by the
/// companion to turn PWM (µs) into a deflection (rad) and by the SITL to report its outputs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoCalibration {
    /// Output channel, 1-based as in SERVO_OUTPUT_RAW (servo1_raw = 1), 1..=[`MAX_SERVO_CHANNEL`].
    pub channel: u8,
    pub min_us: f64,
    pub trim_us: f64,
    pub max_us: f64,
    /// Deflection (rad) reached at `max_us` (and its negative at `min_us`).
    pub max_deflection_rad: f64,
    /// True when a larger pulse means a negative deflection.
    pub reversed: bool,
}

impl ServoCalibration {
    /// Deflection (rad) for a pulse width (µs), piecewise linear about trim, clamped to
    /// `[min_us, max_us]`. Returns `None` for a non-finite pulse or a pulse outside
    /// `[min_us − 100, max_us + 100]` (absurd, treated as bad data by the caller).
    pub fn us_to_rad(&self, us: f64) -> Option<f64> {
        if !us.is_finite() || us < self.min_us - 100.0 || us > self.max_us + 100.0 {
            return None;
        }
        let us = us.clamp(self.min_us, self.max_us);
        let frac = if us >= self.trim_us {
            (us - self.trim_us) / (self.max_us - self.trim_us)
        } else {
            (us - self.trim_us) / (self.trim_us - self.min_us)
        };
        let rad = frac * self.max_deflection_rad;
        Some(if self.reversed { -rad } else { rad })
    }

    /// Pulse width (µs) for a deflection (rad); inverse of [`Self::us_to_rad`], clamped.
    pub fn rad_to_us(&self, rad: f64) -> f64 {
        let rad = if self.reversed { -rad } else { rad };
        let frac = (rad / self.max_deflection_rad).clamp(-1.0, 1.0);
        if frac >= 0.0 {
            self.trim_us + frac * (self.max_us - self.trim_us)
        } else {
            self.trim_us + frac * (self.trim_us - self.min_us)
        }
    }
}

/// Largest accepted surface transport delay (s): what the actuator's command ring holds at
/// 250 Hz (`crate::actuator::DELAY_CAPACITY`).
pub const MAX_DELAY_S: f64 = 0.25;

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// One control surface: its moment coefficients per rad and its actuator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Surface {
    pub name: String,
    /// Rolling-moment coefficient per rad (C_l contribution); dimensional form only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cl_per_rad: Option<f64>,
    /// Pitching-moment coefficient per rad (C_m contribution); dimensional form only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cm_per_rad: Option<f64>,
    /// Yawing-moment coefficient per rad (C_n contribution); dimensional form only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cn_per_rad: Option<f64>,
    /// Angular acceleration [roll, pitch, yaw] (rad/s², body FRD) per rad of deflection at
    /// the reference airspeed and density; normalised form only (scales with ρV²).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accel_rad_s2_per_rad: Option<[f64; 3]>,
    /// 1-σ uncertainty of `accel_rad_s2_per_rad` (rad/s² per rad); normalised form, optional.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_accel_rad_s2_per_rad: Option<[f64; 3]>,
    /// Position limit ± (rad) of the real actuator.
    pub limit_rad: f64,
    /// Rate limit (rad/s) of the real actuator.
    pub rate_limit_rad_s: f64,
    /// First-order lag time constant (s) of the real actuator; 0 = none.
    pub lag_s: f64,
    /// Transport delay (dead time, s) of the real actuator, before its lag: 0 ≤ delay ≤
    /// [`MAX_DELAY_S`]; 0 = none (the default).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub delay_s: f64,
    pub servo: ServoCalibration,
    /// Role of the surface for the autopilot's channel map (`crate::channel_map`): one of
    /// [`crate::channel_map::ROLE_NAMES`]; absent = read from the name (`aileron_left`, …).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub function: Option<String>,
}

/// A whole airframe file, in one of the two forms (module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Airframe {
    pub name: String,
    /// Dimensional form only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<Mass>,
    /// Dimensional form only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub geometry: Option<Geometry>,
    /// Required in the dimensional form, optional in the normalised one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flight: Option<Flight>,
    /// Dimensional form only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub aero: Option<Aero>,
    /// Normalised form only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normalised: Option<Normalised>,
    #[serde(rename = "surface")]
    pub surfaces: Vec<Surface>,
}

impl Airframe {
    /// The shipped seed-000 airframe.
    pub fn cao2019() -> Self {
        // The shipped file is validated by a unit test; failing here is a build defect.
        Self::from_toml_str(CAO2019_TOML, Path::new("sitl/airframes/cao2019.toml"))
            .expect("shipped airframe cao2019.toml is valid")
    }

    /// Read and validate an airframe file.
    pub fn load(path: &Path) -> Result<Self, AirframeError> {
        let text = std::fs::read_to_string(path).map_err(|source| AirframeError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, path)
    }

    /// Parse and validate TOML text; `path` is only used in error messages.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self, AirframeError> {
        let af: Airframe = toml::from_str(text).map_err(|e| AirframeError::Parse {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        af.validate(path)?;
        Ok(af)
    }

    /// Number of surfaces.
    pub fn n_surfaces(&self) -> usize {
        self.surfaces.len()
    }

    /// Index of a surface by name.
    pub fn surface_index(&self, name: &str) -> Option<usize> {
        self.surfaces.iter().position(|s| s.name == name)
    }

    /// Validate an airframe built or changed in code (errors name `<in memory: NAME>`).
    pub fn revalidate(&self) -> Result<(), AirframeError> {
        self.validate(Path::new(&format!("<in memory: {}>", self.name)))
    }

    fn validate(&self, path: &Path) -> Result<(), AirframeError> {
        let check = Check { path };
        let form = check.form(self)?;
        if let Some(m) = &self.mass {
            check.mass(m)?;
        }
        if let Some(g) = &self.geometry {
            check.positive("geometry.wing_span_m", g.wing_span_m)?;
            check.positive("geometry.mean_chord_m", g.mean_chord_m)?;
            check.positive("geometry.wing_area_m2", g.wing_area_m2)?;
        }
        if let Some(f) = &self.flight {
            check.positive("flight.air_density_kg_m3", f.air_density_kg_m3)?;
            check.positive("flight.airspeed_m_s", f.airspeed_m_s)?;
            check.finite("flight.alpha_rad", f.alpha_rad)?;
            check.finite("flight.beta_rad", f.beta_rad)?;
        }
        if let Some(a) = &self.aero {
            check.aero(a)?;
        }
        if let Some(n) = &self.normalised {
            check.normalised(n)?;
        }
        if self.surfaces.is_empty() || self.surfaces.len() > MAX_SURFACES {
            return Err(check.bad(
                "surface",
                &format!(
                    "between 1 and {MAX_SURFACES} surfaces required, got {}",
                    self.surfaces.len()
                ),
            ));
        }
        let mut channels = [false; 256];
        for (i, s) in self.surfaces.iter().enumerate() {
            let k = |f: &str| format!("surface[{i}] ({}).{f}", s.name);
            if s.name.is_empty() {
                return Err(check.bad(&k("name"), "must not be empty"));
            }
            if self.surfaces[..i].iter().any(|o| o.name == s.name) {
                return Err(check.bad(&k("name"), "duplicate surface name"));
            }
            check.surface_gains(s, form, &k)?;
            check.surface(s, &k)?;
            if let Some(f) = &s.function {
                if crate::channel_map::SurfaceRole::parse(f).is_none() {
                    let why = format!("unknown role `{f}`: {}", crate::channel_map::ROLE_NAMES);
                    return Err(check.bad(&k("function"), &why));
                }
            }
            let c = &s.servo;
            if channels[c.channel as usize] {
                return Err(check.bad(&k("servo.channel"), "channel used by another surface"));
            }
            channels[c.channel as usize] = true;
            check.servo(c, &k)?;
        }
        Ok(())
    }
}

/// The checks of [`Airframe::validate`]: each refusal names the key and the file.
pub(crate) struct Check<'a> {
    path: &'a Path,
}

impl Check<'_> {
    pub(crate) fn bad(&self, key: &str, reason: &str) -> AirframeError {
        AirframeError::Invalid {
            path: self.path.to_path_buf(),
            key: key.to_string(),
            reason: reason.to_string(),
        }
    }

    pub(crate) fn finite(&self, key: &str, v: f64) -> Result<(), AirframeError> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(self.bad(key, &format!("must be finite, got {v}")))
        }
    }

    pub(crate) fn positive(&self, key: &str, v: f64) -> Result<(), AirframeError> {
        self.finite(key, v)?;
        if v > 0.0 {
            Ok(())
        } else {
            Err(self.bad(key, &format!("must be > 0, got {v}")))
        }
    }

    /// Positive moments of inertia, and an invertible (positive definite) xz block.
    fn mass(&self, m: &Mass) -> Result<(), AirframeError> {
        self.positive("mass.mass_kg", m.mass_kg)?;
        self.positive("mass.ixx_kg_m2", m.ixx_kg_m2)?;
        self.positive("mass.iyy_kg_m2", m.iyy_kg_m2)?;
        self.positive("mass.izz_kg_m2", m.izz_kg_m2)?;
        self.finite("mass.ixz_kg_m2", m.ixz_kg_m2)?;
        let det_xz = m.ixx_kg_m2 * m.izz_kg_m2 - m.ixz_kg_m2 * m.ixz_kg_m2;
        if det_xz <= 1e-9 * m.ixx_kg_m2 * m.izz_kg_m2 {
            return Err(self.bad(
                "mass.ixz_kg_m2",
                &format!(
                    "inertia matrix is not positive definite / invertible: ixx*izz - ixz^2 = {det_xz}"
                ),
            ));
        }
        Ok(())
    }

    /// Finite stability derivatives.
    fn aero(&self, a: &Aero) -> Result<(), AirframeError> {
        for (k, v) in [
            ("aero.cl_0", a.cl_0),
            ("aero.cn_0", a.cn_0),
            ("aero.cl_beta", a.cl_beta),
            ("aero.cl_p", a.cl_p),
            ("aero.cl_r", a.cl_r),
            ("aero.cm_0", a.cm_0),
            ("aero.cm_alpha", a.cm_alpha),
            ("aero.cm_q", a.cm_q),
            ("aero.cn_beta", a.cn_beta),
            ("aero.cn_r", a.cn_r),
        ] {
            self.finite(k, v)?;
        }
        Ok(())
    }

    /// One surface's moment coefficients, actuator limits and servo channel (1..=16); `k`
    /// names a field of this surface.
    fn surface(&self, s: &Surface, k: &dyn Fn(&str) -> String) -> Result<(), AirframeError> {
        self.positive(&k("limit_rad"), s.limit_rad)?;
        self.positive(&k("rate_limit_rad_s"), s.rate_limit_rad_s)?;
        self.finite(&k("lag_s"), s.lag_s)?;
        if s.lag_s < 0.0 {
            return Err(self.bad(&k("lag_s"), "must be >= 0"));
        }
        self.finite(&k("delay_s"), s.delay_s)?;
        if !(0.0..=MAX_DELAY_S).contains(&s.delay_s) {
            return Err(self.bad(&k("delay_s"), &format!("must be in 0..={MAX_DELAY_S} s")));
        }
        let c = &s.servo;
        if c.channel == 0 || c.channel > MAX_SERVO_CHANNEL {
            return Err(self.bad(
                &k("servo.channel"),
                &format!(
                    "must be 1..={MAX_SERVO_CHANNEL} (the SERVO_OUTPUT_RAW channels the companion reads), got {}",
                    c.channel
                ),
            ));
        }
        Ok(())
    }

    /// Finite, ordered pulse widths and a positive full deflection.
    fn servo(&self, c: &ServoCalibration, k: &dyn Fn(&str) -> String) -> Result<(), AirframeError> {
        for (f, v) in [
            ("servo.min_us", c.min_us),
            ("servo.trim_us", c.trim_us),
            ("servo.max_us", c.max_us),
        ] {
            self.finite(&k(f), v)?;
        }
        if !(c.min_us < c.trim_us && c.trim_us < c.max_us) {
            return Err(self.bad(&k("servo"), "need min_us < trim_us < max_us"));
        }
        self.positive(&k("servo.max_deflection_rad"), c.max_deflection_rad)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("test.toml")
    }

    #[test]
    fn shipped_airframe_is_valid_and_matches_table_1() {
        let af = Airframe::cao2019();
        assert_eq!(af.n_surfaces(), 5);
        let d = af.dimensional().unwrap();
        assert_eq!(af.form(), Form::Dimensional);
        assert_eq!(d.mass.ixx_kg_m2, 2.56);
        assert_eq!(d.aero.cm_q, -9.83);
        assert_eq!(d.aero.cl_0, 0.0);
        assert_eq!(d.surface_coefficients(4)[2], 0.053);
        assert!((d.dynamic_pressure_pa() - 64.5).abs() < 1e-12);
    }

    fn err_of(text: &str) -> String {
        Airframe::from_toml_str(text, p()).unwrap_err().to_string()
    }

    /// The shipped file with `from` replaced by `to` is refused with an error naming every
    /// one of `needles`.
    fn assert_refused(from: &str, to: &str, needles: &[&str]) {
        let e = err_of(&CAO2019_TOML.replace(from, to));
        assert!(needles.iter().all(|n| e.contains(n)), "{e}");
    }

    #[test]
    fn servo_channels_beyond_what_is_read_are_refused() {
        assert_refused(
            "servo = { channel = 5,",
            "servo = { channel = 17,",
            &["servo.channel", "1..=16", "got 17"],
        );
        assert_refused(
            "servo = { channel = 5,",
            "servo = { channel = 0,",
            &["servo.channel", "1..=16"],
        );
        let ok = CAO2019_TOML.replace("servo = { channel = 5,", "servo = { channel = 16,");
        assert!(Airframe::from_toml_str(&ok, p()).is_ok());
    }

    #[test]
    fn missing_key_is_named() {
        assert_refused("iyy_kg_m2 = 10.9", "", &["iyy_kg_m2", "test.toml"]);
    }

    #[test]
    fn negative_inertia_is_refused() {
        assert_refused(
            "ixx_kg_m2 = 2.56",
            "ixx_kg_m2 = -2.56",
            &["mass.ixx_kg_m2", "> 0"],
        );
    }

    #[test]
    fn singular_inertia_is_refused() {
        assert_refused(
            "ixz_kg_m2 = 0.5",
            "ixz_kg_m2 = 5.3785",
            &["mass.ixz_kg_m2", "invertible"],
        );
    }

    #[test]
    fn nan_is_refused() {
        assert_refused("cm_q = -9.83", "cm_q = nan", &["aero.cm_q", "finite"]);
    }

    #[test]
    fn unknown_key_is_refused() {
        assert_refused("cm_q = -9.83", "cm_q = -9.83\ncm_qq = 1.0", &["cm_qq"]);
    }

    #[test]
    fn servo_calibration_round_trips() {
        let af = Airframe::cao2019();
        let c = af.surfaces[0].servo;
        for rad in [-0.4, -0.1, 0.0, 0.2, 0.43] {
            let us = c.rad_to_us(rad);
            assert!((c.us_to_rad(us).unwrap() - rad).abs() < 1e-12);
        }
        assert!(c.us_to_rad(f64::NAN).is_none());
        assert!(c.us_to_rad(5000.0).is_none());
    }
}
