//! Airspeed scheduling of the control model: the model at the measured flight condition.
//!
//! Input: a [`FlightCondition`] — true airspeed V (m/s), air density ρ (kg/m³) and,
//! optionally, the body specific force (m/s², FRD, what an accelerometer measures: ≈ (0, 0,
//! −9.81) in level flight). Output: [`ControlModel::scheduled`], a `Copy` of the model whose
//! terms are scaled from the reference condition (V0, ρ0) of the airframe (`[flight]` of the
//! dimensional form, `[normalised]` reference of the other):
//!
//! ```text
//! rate damping I⁻¹D        × ρV / (ρ0 V0)     (C_lp b/2V …: moment ∝ q̄ · 1/V)
//! B, constant moments      × ρV² / (ρ0 V0²)   (dynamic pressure)
//! K (a_y, a_z)             not scaled, evaluated at the measured specific force, or at the
//!                          steady-flight one of `steady_attitude_rad` (below)
//! gyroscopic −I⁻¹(x × I x) not scaled
//! 1-σ uncertainties        with their terms (`super::sigma`)
//! ```
//!
//! Contracts: no allocation; scheduling always starts from the reference matrices, so it
//! does not compound and scheduling at (V0, ρ0) returns the reference model exactly. V is
//! clamped below at [`AIRSPEED_FLOOR_M_S`] (a reading near stall or on the ground must not
//! shrink the model to nothing); a non-finite or negative V, or a non-finite or
//! non-positive ρ, is replaced by the reference value. Without a measured specific force but
//! with `steady_attitude_rad` (Euler ZYX, rad), K is fed the steady-flight specific force
//! [`crate::kinematics::steady_flight_specific_force`] at that attitude and the (clamped) V:
//! its gravity part enters the constant term and its rate part, (a_y, a_z) ∋ (rV, −qV),
//! enters the rate damping as `K [[0, 0, V], [0, −V, 0]]`, so that every rate Jacobian of the
//! model (a gyro bias's signature, the self-calibration's regressors) holds it; the 1-σ band
//! of K is taken at the gravity part. With neither, the level-flight value
//! [`LEVEL_FLIGHT_SPECIFIC_FORCE_M_S2`] is used (the same as the unscheduled model). A model
//! without a reference (the rate-loop model) is returned unchanged.

use super::ControlModel;
use crate::kinematics::steady_flight_specific_force;
use crate::{Effectiveness, Mat3, Vec3};
use nalgebra::{Matrix3x2, Vector2};

/// Lowest airspeed (m/s) the model is scheduled at; lower readings are clamped to it.
pub const AIRSPEED_FLOOR_M_S: f64 = 5.0;

/// Body specific force (m/s², FRD) of steady level flight: the accelerometer reads −g on z.
pub const LEVEL_FLIGHT_SPECIFIC_FORCE_M_S2: Vec3 =
    Vec3::new(0.0, 0.0, -crate::kinematics::STANDARD_GRAVITY_M_S2);

/// The measured flight condition the model is scheduled at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightCondition {
    /// True airspeed V (m/s).
    pub airspeed_m_s: f64,
    /// Air density ρ (kg/m³).
    pub density_kg_m3: f64,
    /// Body specific force (m/s², FRD) as an accelerometer measures it, if known.
    pub specific_force_m_s2: Option<Vec3>,
    /// Without a measured specific force: the attitude (Euler ZYX, rad) whose steady-flight
    /// specific force K is fed (module doc); `None`: level flight.
    pub steady_attitude_rad: Option<Vec3>,
}

/// The unscheduled (reference) matrices of a model and its reference condition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Reference {
    /// V0 (m/s).
    pub airspeed_m_s: f64,
    /// ρ0 (kg/m³).
    pub density_kg_m3: f64,
    /// Rate-damping moment at the reference (as `ControlModel::damping`).
    pub damping: Mat3,
    /// B at the reference (rad/s² per rad).
    pub b: Effectiveness,
    /// The part of Q that scales with q̄ (rad/s²).
    pub q_aero: Vec3,
    /// K (rad/s² per m/s²) on (a_y, a_z).
    pub specific_force: Matrix3x2<f64>,
    /// The 1-σ uncertainties of the terms at the reference.
    pub sigma: Option<super::TermSigma>,
}

impl Reference {
    /// The reference of `m` (its damping, B and Q taken as the q̄-scaled parts).
    pub fn of(m: &ControlModel, v0: f64, rho0: f64, k: Matrix3x2<f64>) -> Self {
        Self {
            airspeed_m_s: v0,
            density_kg_m3: rho0,
            damping: m.damping,
            b: m.b,
            q_aero: m.q,
            specific_force: k,
            sigma: m.sigma,
        }
    }
}

/// `K (a_y, a_z)` (rad/s²) for a specific force `a` (m/s², body FRD).
pub(crate) fn specific_force_term(k: &Matrix3x2<f64>, a: &Vec3) -> Vec3 {
    k * Vector2::new(a[1], a[2])
}

impl FlightCondition {
    /// The reference condition of a model (the identity schedule), if it has one.
    pub fn reference_of(m: &ControlModel) -> Option<Self> {
        m.reference.map(|r| Self {
            airspeed_m_s: r.airspeed_m_s,
            density_kg_m3: r.density_kg_m3,
            specific_force_m_s2: None,
            steady_attitude_rad: None,
        })
    }
}

impl ControlModel {
    /// This model at the flight condition `c` (module doc for the scaling, clamps and
    /// defaults). Allocation-free.
    pub fn scheduled(&self, c: &FlightCondition) -> Self {
        let Some(r) = self.reference else {
            return *self;
        };
        let v = if c.airspeed_m_s.is_finite() && c.airspeed_m_s >= 0.0 {
            c.airspeed_m_s.max(AIRSPEED_FLOOR_M_S)
        } else {
            r.airspeed_m_s
        };
        let rho = if c.density_kg_m3.is_finite() && c.density_kg_m3 > 0.0 {
            c.density_kg_m3
        } else {
            r.density_kg_m3
        };
        let k_damping = (rho * v) / (r.density_kg_m3 * r.airspeed_m_s);
        let k_qbar = (rho * v * v) / (r.density_kg_m3 * r.airspeed_m_s * r.airspeed_m_s);
        let measured = c
            .specific_force_m_s2
            .filter(|a| a.iter().all(|x| x.is_finite()));
        let steady = c
            .steady_attitude_rad
            .filter(|e| e.iter().all(|x| x.is_finite()));
        // A measured force wins over the attitude.
        let (a, rate_part) = match (measured, steady) {
            (Some(a), _) => (a, Mat3::zeros()),
            (None, Some(e)) => {
                // K (a_y, a_z) with a = gravity part + (·, rV, −qV): the latter is K J y.
                let gravity = steady_flight_specific_force(&e, &Vec3::zeros(), v);
                let j = nalgebra::Matrix2x3::new(0.0, 0.0, v, 0.0, -v, 0.0);
                (gravity, self.inertia * (r.specific_force * j))
            }
            (None, None) => (LEVEL_FLIGHT_SPECIFIC_FORCE_M_S2, Mat3::zeros()),
        };
        Self {
            damping: r.damping * k_damping + rate_part,
            b: r.b * k_qbar,
            q: r.q_aero * k_qbar + specific_force_term(&r.specific_force, &a),
            sigma: r.sigma.map(|s| s.scheduled(k_damping, k_qbar, &a)),
            ..*self
        }
    }

    /// The reference airspeed V0 (m/s) and density ρ0 (kg/m³), if the model is scheduled.
    pub fn reference_condition(&self) -> Option<(f64, f64)> {
        self.reference.map(|r| (r.airspeed_m_s, r.density_kg_m3))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::airframe::Airframe;
    use crate::SurfaceVec;

    fn at(v: f64, rho: f64) -> FlightCondition {
        FlightCondition {
            airspeed_m_s: v,
            density_kg_m3: rho,
            specific_force_m_s2: None,
            steady_attitude_rad: None,
        }
    }

    fn probes() -> [Vec3; 4] {
        [
            Vec3::zeros(),
            Vec3::new(0.3, -0.2, 0.5),
            Vec3::new(-1.5, 0.7, 0.1),
            Vec3::new(2.0, 2.0, -2.0),
        ]
    }

    /// A, B, Q of `a` and `b` agree to `tol` (relative to 1 + the size of the term).
    fn assert_same(a: &ControlModel, b: &ControlModel, tol: f64) {
        for x in probes() {
            let (aa, ab) = (a.a(&x), b.a(&x));
            assert!(
                (aa - ab).norm() <= tol * (1.0 + aa.norm()),
                "A({x}): {aa} vs {ab}"
            );
        }
        assert!((a.b() - b.b()).norm() <= tol * (1.0 + a.b().norm()));
        assert!((a.q() - b.q()).norm() <= tol * (1.0 + a.q().norm()));
    }

    fn cao_with_constants() -> Airframe {
        let mut af = Airframe::cao2019();
        let aero = af.aero.as_mut().unwrap();
        (aero.cl_0, aero.cm_0, aero.cn_0) = (0.01, -0.02, 0.003);
        af.flight.as_mut().unwrap().beta_rad = 0.05;
        af
    }

    #[test]
    fn the_normalised_form_gives_the_same_model() {
        let af = cao_with_constants();
        let dim = ControlModel::from_airframe(&af);
        let norm = ControlModel::from_airframe(&af.to_normalised().unwrap());
        assert_same(&dim, &norm, 1e-12);
        // And at another condition.
        let c = FlightCondition {
            specific_force_m_s2: Some(Vec3::new(0.0, 1.0, -12.0)),
            ..at(17.0, 1.1)
        };
        assert_same(&dim.scheduled(&c), &norm.scheduled(&c), 1e-12);
    }

    #[test]
    fn constant_moment_coefficients_enter_q() {
        let af = cao_with_constants();
        let m = ControlModel::from_airframe(&af);
        let d = af.dimensional().unwrap();
        let qs = d.dynamic_pressure_pa() * d.geometry.wing_area_m2;
        let (b, c) = (d.geometry.wing_span_m, d.geometry.mean_chord_m);
        let a = d.aero;
        let m0 = Vec3::new(
            qs * b * (0.01 + a.cl_beta * 0.05),
            qs * c * -0.02,
            qs * b * (0.003 + a.cn_beta * 0.05),
        );
        let expect = d.inertia().try_inverse().unwrap() * m0;
        assert!((m.q() - expect).norm() < 1e-12, "{} vs {expect}", m.q());
    }

    #[test]
    fn scheduling_at_the_reference_is_the_identity() {
        for af in [
            cao_with_constants(),
            cao_with_constants().to_normalised().unwrap(),
        ] {
            let m = ControlModel::from_airframe(&af);
            let c = FlightCondition::reference_of(&m).unwrap();
            assert_eq!(m.scheduled(&c), m);
            assert_eq!(m.scheduled(&c).scheduled(&c), m);
        }
        let r = ControlModel::rate_loop(0.1);
        assert_eq!(r.scheduled(&at(30.0, 1.0)), r);
    }

    #[test]
    fn terms_scale_with_dynamic_pressure_and_airspeed() {
        let m = ControlModel::from_airframe(&cao_with_constants());
        let (v0, rho0) = m.reference_condition().unwrap();
        // Twice the airspeed at 0.8 × the density.
        let s = m.scheduled(&at(2.0 * v0, 0.8 * rho0));
        let (k1, k2) = (0.8 * 2.0, 0.8 * 4.0);
        let x = Vec3::new(0.4, -0.3, 0.6);
        let rel = |a: Vec3, b: Vec3| (a - b).norm() / (1e-300 + b.norm());
        assert!(rel(s.damping_term(&x), m.damping_term(&x) * k1) < 1e-14);
        assert!(rel(s.gyroscopic_term(&x), m.gyroscopic_term(&x)) < 1e-14);
        assert!((s.b() - m.b() * k2).norm() < 1e-12 * m.b().norm());
        assert!(rel(*s.q(), m.q() * k2) < 1e-14);
        // Scheduling again from the scheduled model does not compound.
        assert_eq!(s.scheduled(&at(v0, rho0)), m);
        let u = SurfaceVec::from_fn(|j, _| 0.01 * j as f64);
        assert!(s.rhs(&x, &u).iter().all(|v| v.is_finite()));
    }

    #[test]
    fn low_and_bad_airspeeds_are_clamped() {
        let m = ControlModel::from_airframe(&cao_with_constants());
        let (v0, rho0) = m.reference_condition().unwrap();
        let floor = m.scheduled(&at(AIRSPEED_FLOOR_M_S, rho0));
        assert_eq!(m.scheduled(&at(0.0, rho0)), floor);
        assert_eq!(m.scheduled(&at(2.0, rho0)), floor);
        assert!((floor.b() - m.b() * (AIRSPEED_FLOOR_M_S / v0).powi(2)).norm() < 1e-12);
        for bad in [f64::NAN, f64::INFINITY, -3.0] {
            assert_eq!(m.scheduled(&at(bad, rho0)), m, "airspeed {bad}");
            assert_eq!(m.scheduled(&at(v0, bad)), m, "density {bad}");
        }
    }

    #[test]
    fn the_specific_force_term_uses_the_measured_specific_force() {
        let text = crate::airframe::normalised::tests::NORMALISED_TOML;
        let af = Airframe::from_toml_str(text, std::path::Path::new("n.toml")).unwrap();
        let m = ControlModel::from_airframe(&af);
        let c0 = Vec3::new(0.0, 0.3, 0.0);
        let k = |a: Vec3| Vec3::new(0.01 * a[2], 0.02 * a[2], 0.05 * a[1]);
        let level = LEVEL_FLIGHT_SPECIFIC_FORCE_M_S2;
        assert!((m.q() - (c0 + k(level))).norm() < 1e-15);
        let a = Vec3::new(0.5, 2.0, -19.6);
        let s = m.scheduled(&FlightCondition {
            specific_force_m_s2: Some(a),
            ..at(25.0, 1.225)
        });
        assert!((s.q() - (c0 + k(a))).norm() < 1e-15, "{}", s.q());
        // Not scaled with q̄: at 2 V0 only c0 grows (×4).
        let s2 = m.scheduled(&FlightCondition {
            specific_force_m_s2: Some(a),
            ..at(50.0, 1.225)
        });
        assert!((s2.q() - (c0 * 4.0 + k(a))).norm() < 1e-14, "{}", s2.q());
        // The normalised damping is the file's matrix (no gyroscopic part at x = 0).
        assert!((m.a(&Vec3::zeros())[(0, 2)] - 1.0).abs() < 1e-15);
        assert_eq!(m.b()[(0, 0)], 60.0);
    }

    #[test]
    fn the_steady_flight_specific_force_is_the_measured_one_of_that_flight_and_moves_the_damping() {
        // At any rate x, the model scheduled at an attitude's steady-flight specific force
        // equals the model scheduled at that force as if measured; its rate part is damping.
        let text = crate::airframe::normalised::tests::NORMALISED_TOML;
        let af = Airframe::from_toml_str(text, std::path::Path::new("n.toml")).unwrap();
        let m = ControlModel::from_airframe(&af);
        let e = Vec3::new(0.6, -0.15, 2.0);
        let v = 21.0;
        let steady = m.scheduled(&FlightCondition {
            steady_attitude_rad: Some(e),
            ..at(v, 1.1)
        });
        let u = SurfaceVec::from_element(0.05);
        for x in probes() {
            let f = steady_flight_specific_force(&e, &x, v);
            let measured = m.scheduled(&FlightCondition {
                specific_force_m_s2: Some(f),
                ..at(v, 1.1)
            });
            let (a, b) = (steady.rhs(&x, &u), measured.rhs(&x, &u));
            assert!((a - b).norm() < 1e-12, "x {x}: {a} vs {b}");
        }
        // The rate part is in A: K's yaw row on a_y (0.05) times V on r.
        let plain = m.scheduled(&at(v, 1.1));
        let da = steady.a(&Vec3::zeros()) - plain.a(&Vec3::zeros());
        assert!((da[(2, 2)] - 0.05 * v).abs() < 1e-12, "{da}");
        // A measured force wins over the attitude.
        let both = m.scheduled(&FlightCondition {
            specific_force_m_s2: Some(LEVEL_FLIGHT_SPECIFIC_FORCE_M_S2),
            steady_attitude_rad: Some(e),
            ..at(v, 1.1)
        });
        assert_eq!(both, plain);
    }
}
