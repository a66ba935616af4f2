//! The two airframe forms: the normalised one (moments per unit inertia, what identification
//! produces and what users can measure) and the checked view of the dimensional one.
//!
//! Inputs: the `[normalised]` section of an airframe file and per surface
//! `accel_rad_s2_per_rad`, or the dimensional sections. Outputs: [`Normalised`] (plain data),
//! [`Dimensional`] (a view with every dimensional key present), [`Form`], the form checks,
//! and [`Airframe::to_normalised`] (dimensional → normalised, exact up to rounding).
//!
//! Units and frames: body FRD; rows roll, pitch, yaw; angular accelerations in rad/s² at the
//! reference airspeed V0 (m/s) and density ρ0 (kg/m³). How each block scales with the
//! measured airspeed V and density ρ (applied by `model::ControlModel::scheduled`):
//!
//! ```text
//! ẋ = s1 · D x + s2 · (c0 + B δ) + K (a_y, a_z) − I⁻¹ (x × I x)
//! s1 = ρV / (ρ0 V0)   (rate damping: b/2V, c/2V at the measured V)
//! s2 = ρV² / (ρ0 V0²) (constant and control moments: dynamic pressure)
//! K  not scaled (the specific force (a_y, a_z), m/s², body FRD, is already ∝ q̄)
//! ```
//!
//! `D` = `rate_damping_per_s` (1/s), `c0` = `constant_rad_s2`, `K` =
//! `specific_force_rad_s2_per_m_s2` (default 0), `I` = `inertia_shape_kg_m2`
//! `[Ixx, Iyy, Izz, Ixz]` (any common scale; only the ratios enter the gyroscopic term;
//! absent = no gyroscopic term). `[normalised.sigma]` holds optional 1-σ uncertainties of
//! the same shapes (≥ 0), carried for reporting; they do not enter the model.
//! `specific_force_source` says which (a_y, a_z) K was identified on, and so which the
//! companion must feed it: `"accelerometer"` (default: the IMU's reading) or
//! `"steady_flight"` (`crate::kinematics::steady_flight_specific_force` from the attitude, the
//! gyro and the airspeed: for links that send no accelerometer).
//!
//! Contract: exactly one form per file; a key of the other form is refused by name.

use super::{Aero, Airframe, AirframeError, Check, Flight, Geometry, Mass, Surface};
use crate::model::ControlModel;
use crate::Mat3;
use serde::{Deserialize, Serialize};

/// Which form an airframe file is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Form {
    /// `[mass]`, `[geometry]`, `[flight]`, `[aero]`, `c*_per_rad` per surface.
    Dimensional,
    /// `[normalised]`, `accel_rad_s2_per_rad` per surface.
    Normalised,
}

/// The `[normalised]` section (module doc for the meaning and scaling of each key).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Normalised {
    /// V0 (m/s): the airspeed the coefficients hold at.
    pub reference_airspeed_m_s: f64,
    /// ρ0 (kg/m³): the density the coefficients hold at.
    pub reference_density_kg_m3: f64,
    /// D = ∂ẋ/∂x at V0, ρ0 (1/s), rows roll, pitch, yaw; scales with ρV.
    pub rate_damping_per_s: [[f64; 3]; 3],
    /// c0 (rad/s²) at V0, ρ0; scales with ρV².
    pub constant_rad_s2: [f64; 3],
    /// K (rad/s² per m/s²), columns (a_y, a_z) of the body specific force; not scaled.
    #[serde(default)]
    pub specific_force_rad_s2_per_m_s2: [[f64; 2]; 3],
    /// What (a_y, a_z) K multiplies (module doc).
    #[serde(default, skip_serializing_if = "SpecificForceSource::is_accelerometer")]
    pub specific_force_source: SpecificForceSource,
    /// `[Ixx, Iyy, Izz, Ixz]` (kg·m², any common scale) for the gyroscopic term.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia_shape_kg_m2: Option<[f64; 4]>,
    /// 1-σ uncertainties, from identification.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma: Option<NormalisedSigma>,
}

/// Where the specific force K multiplies comes from (`specific_force_source`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpecificForceSource {
    /// The accelerometer (HIGHRES_IMU / SCALED_IMU), m/s², body FRD.
    #[default]
    Accelerometer,
    /// The steady-flight specific force of the attitude, the gyro and the airspeed.
    SteadyFlight,
}

impl SpecificForceSource {
    /// True for the default (not written to a file).
    pub fn is_accelerometer(&self) -> bool {
        *self == SpecificForceSource::Accelerometer
    }
}

/// `[normalised.sigma]`: 1-σ uncertainty of each coefficient (same units and shapes).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct NormalisedSigma {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_damping_per_s: Option<[[f64; 3]; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub constant_rad_s2: Option<[f64; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub specific_force_rad_s2_per_m_s2: Option<[[f64; 2]; 3]>,
}

impl Normalised {
    /// The inertia shape as a matrix (kg·m², body FRD, seed 000 eq. 4 layout), if given.
    pub fn inertia_shape(&self) -> Option<Mat3> {
        self.inertia_shape_kg_m2
            .map(|[ixx, iyy, izz, ixz]| inertia_matrix(ixx, iyy, izz, ixz))
    }
}

/// `[[Ixx, 0, Ixz], [0, Iyy, 0], [Ixz, 0, Izz]]`.
fn inertia_matrix(ixx: f64, iyy: f64, izz: f64, ixz: f64) -> Mat3 {
    Mat3::new(ixx, 0.0, ixz, 0.0, iyy, 0.0, ixz, 0.0, izz)
}

/// A dimensional airframe with every dimensional key present (from [`Airframe::dimensional`]).
#[derive(Debug, Clone, Copy)]
pub struct Dimensional<'a> {
    pub mass: &'a Mass,
    pub geometry: &'a Geometry,
    pub flight: &'a Flight,
    pub aero: &'a Aero,
    pub surfaces: &'a [Surface],
}

impl Dimensional<'_> {
    /// Inertia matrix (kg·m², body FRD).
    pub fn inertia(&self) -> Mat3 {
        let m = self.mass;
        inertia_matrix(m.ixx_kg_m2, m.iyy_kg_m2, m.izz_kg_m2, m.ixz_kg_m2)
    }

    /// Dynamic pressure q̄ = ½ ρ V² (Pa) at the `[flight]` condition.
    pub fn dynamic_pressure_pa(&self) -> f64 {
        0.5 * self.flight.air_density_kg_m3 * self.flight.airspeed_m_s.powi(2)
    }

    /// `[cl_per_rad, cm_per_rad, cn_per_rad]` of surface `j` (validated present).
    pub fn surface_coefficients(&self, j: usize) -> [f64; 3] {
        let s = &self.surfaces[j];
        [
            s.cl_per_rad.unwrap_or(0.0),
            s.cm_per_rad.unwrap_or(0.0),
            s.cn_per_rad.unwrap_or(0.0),
        ]
    }
}

impl Airframe {
    /// Which form this (validated) airframe is in.
    pub fn form(&self) -> Form {
        if self.normalised.is_some() {
            Form::Normalised
        } else {
            Form::Dimensional
        }
    }

    /// The dimensional data, or [`AirframeError::NotDimensional`] for a normalised airframe
    /// (the built-in simulator's plant needs the physics, not the per-inertia model).
    pub fn dimensional(&self) -> Result<Dimensional<'_>, AirframeError> {
        let not = || AirframeError::NotDimensional {
            name: self.name.clone(),
        };
        if self.normalised.is_some() {
            return Err(not());
        }
        Ok(Dimensional {
            mass: self.mass.as_ref().ok_or_else(not)?,
            geometry: self.geometry.as_ref().ok_or_else(not)?,
            flight: self.flight.as_ref().ok_or_else(not)?,
            aero: self.aero.as_ref().ok_or_else(not)?,
            surfaces: &self.surfaces,
        })
    }

    /// The same airframe in the normalised form (reference = its `[flight]` V and ρ, no
    /// specific-force terms, inertia shape = its inertia); the control model is the same to
    /// rounding. A normalised airframe is returned as it is.
    pub fn to_normalised(&self) -> Result<Airframe, AirframeError> {
        if self.normalised.is_some() {
            return Ok(self.clone());
        }
        let d = self.dimensional()?;
        let m = ControlModel::from_airframe(self);
        let damping = m.a(&crate::Vec3::zeros());
        let mut out = self.clone();
        out.normalised = Some(Normalised {
            reference_airspeed_m_s: d.flight.airspeed_m_s,
            reference_density_kg_m3: d.flight.air_density_kg_m3,
            rate_damping_per_s: std::array::from_fn(|i| std::array::from_fn(|j| damping[(i, j)])),
            constant_rad_s2: std::array::from_fn(|i| m.q()[i]),
            specific_force_rad_s2_per_m_s2: [[0.0; 2]; 3],
            specific_force_source: SpecificForceSource::Accelerometer,
            inertia_shape_kg_m2: Some([
                d.mass.ixx_kg_m2,
                d.mass.iyy_kg_m2,
                d.mass.izz_kg_m2,
                d.mass.ixz_kg_m2,
            ]),
            sigma: None,
        });
        for (j, s) in out.surfaces.iter_mut().enumerate() {
            s.accel_rad_s2_per_rad = Some(std::array::from_fn(|i| m.b()[(i, j)]));
            (s.cl_per_rad, s.cm_per_rad, s.cn_per_rad) = (None, None, None);
        }
        (out.mass, out.geometry, out.aero) = (None, None, None);
        Ok(out)
    }
}

const DIMENSIONAL_SECTIONS: &str = "[mass], [geometry], [flight] and [aero]";

impl Check<'_> {
    /// Exactly one form: `[normalised]` excludes `[mass]`, `[geometry]`, `[aero]`; without it
    /// all of `[mass]`, `[geometry]`, `[flight]`, `[aero]` are required.
    pub(crate) fn form(&self, af: &Airframe) -> Result<Form, AirframeError> {
        let dims = [
            ("mass", af.mass.is_some()),
            ("geometry", af.geometry.is_some()),
            ("aero", af.aero.is_some()),
            ("flight", af.flight.is_some()),
        ];
        if af.normalised.is_some() {
            if let Some((k, _)) = dims[..3].iter().find(|(_, present)| *present) {
                return Err(self.bad(
                    k,
                    "the normalised form ([normalised]) replaces [mass], [geometry] and [aero]: \
                     give one form per file",
                ));
            }
            return Ok(Form::Normalised);
        }
        if let Some((k, _)) = dims.iter().find(|(_, present)| !*present) {
            return Err(self.bad(
                k,
                &format!(
                    "missing: the dimensional form needs {DIMENSIONAL_SECTIONS}; \
                     or give the normalised form ([normalised])"
                ),
            ));
        }
        Ok(Form::Dimensional)
    }

    /// One surface's derivative keys are those of the file's form, all present, finite.
    pub(crate) fn surface_gains(
        &self,
        s: &Surface,
        form: Form,
        k: &dyn Fn(&str) -> String,
    ) -> Result<(), AirframeError> {
        let dim = [
            ("cl_per_rad", s.cl_per_rad),
            ("cm_per_rad", s.cm_per_rad),
            ("cn_per_rad", s.cn_per_rad),
        ];
        match form {
            Form::Dimensional => {
                for (f, v) in dim {
                    let v = v.ok_or_else(|| self.bad(&k(f), "missing (dimensional form)"))?;
                    self.finite(&k(f), v)?;
                }
                for (f, v) in [
                    ("accel_rad_s2_per_rad", s.accel_rad_s2_per_rad.is_some()),
                    (
                        "sigma_accel_rad_s2_per_rad",
                        s.sigma_accel_rad_s2_per_rad.is_some(),
                    ),
                ] {
                    if v {
                        return Err(self.bad(
                            &k(f),
                            "normalised-form key in a dimensional airframe (no [normalised])",
                        ));
                    }
                }
            }
            Form::Normalised => {
                if let Some((f, _)) = dim.iter().find(|(_, v)| v.is_some()) {
                    return Err(self.bad(
                        &k(f),
                        "dimensional-form key in a normalised airframe: use accel_rad_s2_per_rad",
                    ));
                }
                let a = s.accel_rad_s2_per_rad.ok_or_else(|| {
                    self.bad(&k("accel_rad_s2_per_rad"), "missing (normalised form)")
                })?;
                self.all(&k("accel_rad_s2_per_rad"), &a, false)?;
                if let Some(sg) = &s.sigma_accel_rad_s2_per_rad {
                    self.all(&k("sigma_accel_rad_s2_per_rad"), sg, true)?;
                }
            }
        }
        Ok(())
    }

    /// Every number finite (and ≥ 0 if `non_negative`).
    fn all(&self, key: &str, v: &[f64], non_negative: bool) -> Result<(), AirframeError> {
        for &x in v {
            self.finite(key, x)?;
            if non_negative && x < 0.0 {
                return Err(self.bad(key, &format!("must be >= 0 (a 1-sigma), got {x}")));
            }
        }
        Ok(())
    }

    /// The `[normalised]` section: positive reference, finite coefficients, a positive
    /// definite inertia shape, non-negative sigmas.
    pub(crate) fn normalised(&self, n: &Normalised) -> Result<(), AirframeError> {
        self.positive(
            "normalised.reference_airspeed_m_s",
            n.reference_airspeed_m_s,
        )?;
        self.positive(
            "normalised.reference_density_kg_m3",
            n.reference_density_kg_m3,
        )?;
        self.all(
            "normalised.rate_damping_per_s",
            n.rate_damping_per_s.as_flattened(),
            false,
        )?;
        self.all("normalised.constant_rad_s2", &n.constant_rad_s2, false)?;
        self.all(
            "normalised.specific_force_rad_s2_per_m_s2",
            n.specific_force_rad_s2_per_m_s2.as_flattened(),
            false,
        )?;
        if let Some([ixx, iyy, izz, ixz]) = n.inertia_shape_kg_m2 {
            let key = "normalised.inertia_shape_kg_m2";
            for v in [ixx, iyy, izz] {
                self.positive(key, v)?;
            }
            self.finite(key, ixz)?;
            if ixx * izz - ixz * ixz <= 1e-9 * ixx * izz {
                return Err(self.bad(key, "not positive definite: Ixx*Izz - Ixz^2 <= 0"));
            }
        }
        if let Some(s) = &n.sigma {
            let k = "normalised.sigma.";
            if let Some(v) = &s.rate_damping_per_s {
                self.all(&format!("{k}rate_damping_per_s"), v.as_flattened(), true)?;
            }
            if let Some(v) = &s.constant_rad_s2 {
                self.all(&format!("{k}constant_rad_s2"), v, true)?;
            }
            if let Some(v) = &s.specific_force_rad_s2_per_m_s2 {
                let key = format!("{k}specific_force_rad_s2_per_m_s2");
                self.all(&key, v.as_flattened(), true)?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::airframe::CAO2019_TOML;
    use std::path::Path;

    /// The schema of the normalised form, as an identification run writes it.
    pub(crate) const NORMALISED_TOML: &str = r#"
name = "plane"
[normalised]
reference_airspeed_m_s = 25.0
reference_density_kg_m3 = 1.225
rate_damping_per_s = [[-8.0, 0.0, 1.0], [0.0, -6.0, 0.0], [0.5, 0.0, -1.5]]
constant_rad_s2 = [0.0, 0.3, 0.0]
specific_force_rad_s2_per_m_s2 = [[0.0, 0.01], [0.0, 0.02], [0.05, 0.0]]
inertia_shape_kg_m2 = [1.0, 1.2, 2.0, 0.0]
[normalised.sigma]
rate_damping_per_s = [[0.1, 0.0, 0.1], [0.0, 0.2, 0.0], [0.1, 0.0, 0.1]]
constant_rad_s2 = [0.01, 0.01, 0.01]
specific_force_rad_s2_per_m_s2 = [[0.0, 0.001], [0.0, 0.001], [0.001, 0.0]]

[[surface]]
name = "aileron"
accel_rad_s2_per_rad = [60.0, 0.0, -3.0]
sigma_accel_rad_s2_per_rad = [2.0, 0.1, 0.5]
limit_rad = 0.5
rate_limit_rad_s = 5.0
lag_s = 0.02
servo = { channel = 1, min_us = 1100.0, trim_us = 1500.0, max_us = 1900.0, max_deflection_rad = 0.5, reversed = false }

[[surface]]
name = "elevator"
accel_rad_s2_per_rad = [0.0, -40.0, 0.0]
limit_rad = 0.5
rate_limit_rad_s = 5.0
lag_s = 0.02
servo = { channel = 2, min_us = 1100.0, trim_us = 1500.0, max_us = 1900.0, max_deflection_rad = 0.5, reversed = false }
"#;

    fn parse(text: &str) -> Result<Airframe, AirframeError> {
        Airframe::from_toml_str(text, Path::new("n.toml"))
    }

    fn refused(text: &str, needles: &[&str]) {
        let e = parse(text).unwrap_err().to_string();
        assert!(needles.iter().all(|n| e.contains(n)), "{e}");
    }

    #[test]
    fn the_normalised_schema_loads() {
        let af = parse(NORMALISED_TOML).unwrap();
        assert_eq!(af.form(), Form::Normalised);
        let n = af.normalised.as_ref().unwrap();
        assert_eq!(n.rate_damping_per_s[2][0], 0.5);
        assert_eq!(n.specific_force_rad_s2_per_m_s2[2][0], 0.05);
        assert_eq!(n.sigma.as_ref().unwrap().constant_rad_s2, Some([0.01; 3]));
        assert_eq!(af.surfaces[0].accel_rad_s2_per_rad, Some([60.0, 0.0, -3.0]));
        assert!(af.flight.is_none());
        // Optional keys: no sigma, no specific force, no inertia shape.
        let minimal = NORMALISED_TOML
            .replace(
                "specific_force_rad_s2_per_m_s2 = [[0.0, 0.01], [0.0, 0.02], [0.05, 0.0]]\n",
                "",
            )
            .replace("inertia_shape_kg_m2 = [1.0, 1.2, 2.0, 0.0]\n", "");
        let (head, tail) = (
            &minimal[..minimal.find("[normalised.sigma]").unwrap()],
            &minimal[minimal.find("[[surface]]").unwrap()..],
        );
        let minimal = format!("{head}{tail}");
        let af = parse(&minimal).unwrap();
        let n = af.normalised.unwrap();
        assert!(n.sigma.is_none() && n.inertia_shape_kg_m2.is_none());
        assert_eq!(n.specific_force_rad_s2_per_m_s2, [[0.0; 2]; 3]);
    }

    #[test]
    fn a_normalised_airframe_has_no_dimensional_view() {
        let af = parse(NORMALISED_TOML).unwrap();
        let e = af.dimensional().unwrap_err().to_string();
        assert!(
            e.contains("`plane`") && e.contains("normalised form"),
            "{e}"
        );
        assert!(Airframe::cao2019().dimensional().is_ok());
    }

    #[test]
    fn mixed_forms_are_refused_by_key() {
        let mass = "[mass]\nmass_kg = 1.0\nixx_kg_m2 = 1.0\niyy_kg_m2 = 1.0\nizz_kg_m2 = 1.0\nixz_kg_m2 = 0.0\n";
        refused(
            &format!("{NORMALISED_TOML}\n{mass}"),
            &["`mass`", "one form per file"],
        );
        refused(
            &NORMALISED_TOML.replace(
                "accel_rad_s2_per_rad = [0.0, -40.0, 0.0]",
                "cm_per_rad = -1.0",
            ),
            &[
                "surface[1] (elevator).cm_per_rad",
                "use accel_rad_s2_per_rad",
            ],
        );
        refused(
            &NORMALISED_TOML.replace("accel_rad_s2_per_rad = [0.0, -40.0, 0.0]\n", ""),
            &["surface[1] (elevator).accel_rad_s2_per_rad", "missing"],
        );
        refused(
            &CAO2019_TOML.replace(
                "cn_per_rad = 0.053",
                "cn_per_rad = 0.053\naccel_rad_s2_per_rad = [0.0, 0.0, 1.0]",
            ),
            &[
                "surface[4] (rudder).accel_rad_s2_per_rad",
                "dimensional airframe",
            ],
        );
        refused(
            &CAO2019_TOML.replace("cn_per_rad = 0.053\n", ""),
            &["surface[4] (rudder).cn_per_rad", "missing"],
        );
        let (i, j) = (
            CAO2019_TOML.find("[aero]").unwrap(),
            CAO2019_TOML.find("[[surface]]").unwrap(),
        );
        let no_aero = format!("{}{}", &CAO2019_TOML[..i], &CAO2019_TOML[j..]);
        refused(&no_aero, &["`aero`", "missing", "[normalised]"]);
    }

    #[test]
    fn bad_normalised_values_are_refused_by_key() {
        refused(
            &NORMALISED_TOML.replace(
                "reference_airspeed_m_s = 25.0",
                "reference_airspeed_m_s = 0.0",
            ),
            &["normalised.reference_airspeed_m_s", "> 0"],
        );
        refused(
            &NORMALISED_TOML.replace("[0.0, -6.0, 0.0]", "[0.0, nan, 0.0]"),
            &["normalised.rate_damping_per_s", "finite"],
        );
        refused(
            &NORMALISED_TOML.replace("[1.0, 1.2, 2.0, 0.0]", "[1.0, 1.2, 2.0, 3.0]"),
            &["normalised.inertia_shape_kg_m2", "positive definite"],
        );
        refused(
            &NORMALISED_TOML.replace(
                "constant_rad_s2 = [0.01, 0.01, 0.01]",
                "constant_rad_s2 = [0.01, -0.01, 0.01]",
            ),
            &["normalised.sigma.constant_rad_s2", ">= 0"],
        );
        refused(
            &NORMALISED_TOML.replace("[2.0, 0.1, 0.5]", "[2.0, -0.1, 0.5]"),
            &["sigma_accel_rad_s2_per_rad", ">= 0"],
        );
        refused(
            &NORMALISED_TOML.replace(
                "constant_rad_s2 = [0.0, 0.3, 0.0]",
                "constant_rad_s2 = [0.0, 0.3]",
            ),
            &["n.toml"],
        );
        refused(
            &NORMALISED_TOML.replace(
                "reference_density_kg_m3 = 1.225",
                "reference_density_kg_m3 = 1.225\nfoo = 1",
            ),
            &["foo"],
        );
    }

    #[test]
    fn to_normalised_round_trips_through_toml() {
        let n = Airframe::cao2019().to_normalised().unwrap();
        assert_eq!(n.form(), Form::Normalised);
        let text = toml::to_string(&n).unwrap();
        let back = parse(&text).unwrap();
        assert_eq!(back, n);
    }
}
