//! Parameter specs, the declaration macro and the numerical core's parameter sets.
//!
//! Inputs: none (plain data, loaded from the parameter file by `mavftc-link`'s `config`).
//! Outputs: [`ParamSpec`] (one tunable: `section.key`, unit, inclusive range, doc line),
//! [`ParamValue`] and [`check_range`] (the range check every spec implies), [`ParamError`],
//! the [`param_set!`](crate::param_set) macro that declares a section from one entry per
//! parameter ([`declare`]), and the observer ([`RbfParams`], `[observer]`) and FTC
//! ([`FtcParams`], `[ftc]`) sections. Units are given per parameter (SI; rad, s).
//!
//! Contract: each section's type owns its specs (`Type::SPECS`) and its checks
//! (`Type::validate`); the parameter file loader only gathers them. Ranges apply to every
//! element of an array; a bool counts as 0/1; named choices (enums) carry a nominal `0..1`
//! range that is printed but holds no number to check.

pub mod declare;

use crate::Mat3;
use serde::{Deserialize, Serialize};

pub use crate::param_set;

/// Description of one parameter.
#[derive(Debug, Clone, Copy)]
pub struct ParamSpec {
    /// `section.key`.
    pub name: &'static str,
    pub unit: &'static str,
    /// Inclusive range (applies to every element of an array).
    pub min: f64,
    pub max: f64,
    pub doc: &'static str,
}

#[macro_export]
/// A [`ParamSpec`] literal: `p!(name, unit, min, max, doc)`.
macro_rules! p {
    ($name:expr, $unit:expr, $min:expr, $max:expr, $doc:expr) => {
        $crate::params::ParamSpec {
            name: $name,
            unit: $unit,
            min: $min as f64,
            max: $max as f64,
            doc: $doc,
        }
    };
}

/// A parameter value refused by its spec or by a cross-field rule.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("parameter `{name}`: {reason}")]
pub struct ParamError {
    /// `section.key`.
    pub name: &'static str,
    pub reason: String,
}

impl ParamError {
    /// The key without its section.
    pub fn key(&self) -> &'static str {
        let name: &'static str = self.name;
        name.split_once('.').map_or(name, |(_, k)| k)
    }
}

/// A value a parameter can hold, seen as the numbers its range applies to.
pub trait ParamValue {
    /// Calls `f` on every number held (row-major for arrays; a bool as 0/1), stopping at the
    /// first error. A named choice (enum) holds none: the default does nothing.
    fn try_each_number<E>(&self, f: &mut dyn FnMut(f64) -> Result<(), E>) -> Result<(), E> {
        let _ = f;
        Ok(())
    }
}

impl ParamValue for f64 {
    fn try_each_number<E>(&self, f: &mut dyn FnMut(f64) -> Result<(), E>) -> Result<(), E> {
        f(*self)
    }
}

impl ParamValue for u8 {
    fn try_each_number<E>(&self, f: &mut dyn FnMut(f64) -> Result<(), E>) -> Result<(), E> {
        f(*self as f64)
    }
}

impl ParamValue for usize {
    fn try_each_number<E>(&self, f: &mut dyn FnMut(f64) -> Result<(), E>) -> Result<(), E> {
        f(*self as f64)
    }
}

impl ParamValue for bool {
    fn try_each_number<E>(&self, f: &mut dyn FnMut(f64) -> Result<(), E>) -> Result<(), E> {
        f(if *self { 1.0 } else { 0.0 })
    }
}

impl<T: ParamValue, const N: usize> ParamValue for [T; N] {
    fn try_each_number<E>(&self, f: &mut dyn FnMut(f64) -> Result<(), E>) -> Result<(), E> {
        self.iter().try_for_each(|x| x.try_each_number(&mut *f))
    }
}

impl ParamValue for AllocatorKind {}

/// Every number of `value` finite and inside `spec`'s inclusive range.
pub fn check_range(spec: &'static ParamSpec, value: &impl ParamValue) -> Result<(), ParamError> {
    value.try_each_number(&mut |x| {
        if !x.is_finite() {
            return Err(ParamError {
                name: spec.name,
                reason: format!("must be finite, got {x}"),
            });
        }
        if x < spec.min || x > spec.max {
            return Err(ParamError {
                name: spec.name,
                reason: format!("{x} {} is outside [{}, {}]", spec.unit, spec.min, spec.max),
            });
        }
        Ok(())
    })
}

/// `k m`, element by element (for constants derived from other constants).
const fn scaled(m: [[f64; 3]; 3], k: f64) -> [[f64; 3]; 3] {
    let mut out = [[0.0; 3]; 3];
    let mut i = 0;
    while i < 3 {
        let mut j = 0;
        while j < 3 {
            out[i][j] = k * m[i][j];
            j += 1;
        }
        i += 1;
    }
    out
}

/// Symmetric (to 1e-12 relative) and positive definite (Cholesky succeeds).
fn is_spd(m: &Mat3) -> bool {
    (m - m.transpose()).norm() <= 1e-12 * m.norm() && m.cholesky().is_some()
}

param_set! {
    /// RBF adaptive observer parameters (seed 000 eqs. 9-19): the `[observer]` section.
    ///
    /// Defaults: the paper's P; Qₗ = 100 P, which damps the weight loop at γ = 10 (the
    /// paper's Qₗ leaves it almost undamped, see `estimate::rbf`); N = 27 nodes on a 3×3×3 grid
    /// over ±0.5 rad/s with width 1 rad/s (every node active for residuals inside ±0.5 rad/s);
    /// M_w = 100, a bound that only catches divergence; γ = 10 instead of the paper's 0.01, so
    /// that f̂ follows the §5 fault. The measurements behind γ and Qₗ, with the commands that
    /// rerun them, are in `docs/measurements.md`.
    ///
    /// `validate`: ranges, then P and Qₗ symmetric positive definite, then `grid_per_axis ≥ 1`.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct RbfParams in "observer"
        validate: [Self::check_ranges, Self::rules] -> ParamError
    {
        grid_per_axis: usize = 3, "-", [1, 7],
            "RBF centres per residual axis; N = grid³ nodes (paper: not given)";
        centre_span_rad_s: f64 = 0.5, "rad/s", [0.0, 100.0],
            "RBF centres span [-span, span] on each residual axis";
        width_rad_s: f64 = 1.0, "rad/s", [1e-6, 1e3],
            "RBF width ζ (same for every node); must be > 0";
        gamma: f64 = 10.0, "-", [1e-9, 1e6],
            "RBF weight adaptation gain γ (paper: 0.01)";
        weight_bound: f64 = 100.0, "-", [1e-6, 1e9],
            "projection bound M_w on ‖Ŵ‖_F (M_w ≥ ‖Ŵ(0)‖ = 0)";
        p_matrix: [[f64; 3]; 3] = Self::PAPER_P, "-", [-1e6, 1e6],
            "Lyapunov matrix P (symmetric positive definite; paper values)";
        q_lyapunov: [[f64; 3]; 3] = Self::DEFAULT_QL, "-", [-1e6, 1e6],
            "Lyapunov matrix Qₗ (symmetric positive definite; default 100 P, paper: [[300,20,10],[20,60,0],[10,0,300]])";
    }
}

impl RbfParams {
    /// The paper's P.
    pub const PAPER_P: [[f64; 3]; 3] = [[49.0, 7.0, 0.0], [7.0, 50.0, 7.0], [0.0, 7.0, 50.0]];
    /// The paper's Qₗ.
    pub const PAPER_QL: [[f64; 3]; 3] =
        [[300.0, 20.0, 10.0], [20.0, 60.0, 0.0], [10.0, 0.0, 300.0]];
    /// The default Qₗ = 100 P (see [`RbfParams`]).
    pub const DEFAULT_QL: [[f64; 3]; 3] = scaled(Self::PAPER_P, 100.0);
    /// The paper's γ.
    pub const PAPER_GAMMA: f64 = 0.01;

    /// The paper's values where it gives them (P, Qₗ, γ), our defaults elsewhere.
    pub fn paper() -> Self {
        Self {
            gamma: Self::PAPER_GAMMA,
            q_lyapunov: Self::PAPER_QL,
            ..Self::default()
        }
    }

    pub fn p_matrix(&self) -> Mat3 {
        Mat3::from_fn(|i, j| self.p_matrix[i][j])
    }

    pub fn q_lyapunov(&self) -> Mat3 {
        Mat3::from_fn(|i, j| self.q_lyapunov[i][j])
    }

    /// Node count N.
    pub fn nodes(&self) -> usize {
        self.grid_per_axis.pow(3)
    }

    /// Cross-field rules: P and Qₗ symmetric positive definite, at least one node per axis.
    pub fn rules(&self) -> Result<(), ParamError> {
        let refuse = |name: &'static str, reason: &str| ParamError {
            name,
            reason: reason.into(),
        };
        if !is_spd(&self.p_matrix()) {
            return Err(refuse(
                "observer.p_matrix",
                "must be symmetric positive definite",
            ));
        }
        if !is_spd(&self.q_lyapunov()) {
            return Err(refuse(
                "observer.q_lyapunov",
                "must be symmetric positive definite",
            ));
        }
        if self.grid_per_axis == 0 {
            return Err(refuse("observer.grid_per_axis", "must be >= 1"));
        }
        Ok(())
    }
}

/// Allocation algorithm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AllocatorKind {
    /// Moore-Penrose pseudo-inverse B⁺, then clipping to the limits.
    Pinv,
    /// Redistributed pseudo-inverse: saturated surfaces are fixed at their limit and the
    /// remaining demand is re-allocated over the others.
    Redistributed,
    /// Redistributed, and when the demand is unattainable roll/pitch first, yaw scaled down.
    Prioritised,
}

param_set! {
    /// Robust FTC parameters (seed 000 eqs. 23-25): the `[ftc]` section. Defaults: the
    /// paper's λ1 = λ2 = 5 and k = 0.5; anti-windup on; the redistributed allocator.
    ///
    /// `validate`: ranges (no cross-field rule).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct FtcParams in "ftc"
        validate: [Self::check_ranges] -> ParamError
    {
        lambda1: f64 = 5.0, "1/s", [0.0, 1e4],
            "proportional gain λ1 of the tracking error (eq. 23; paper 5)";
        lambda2: f64 = 5.0, "1/s²", [0.0, 1e6],
            "integral gain λ2 of the tracking error (eq. 23; paper 5)";
        k: f64 = 0.5, "-", [1e-3, 1e3],
            "robustness level k of u_rc = (k²+1)/(2k²) s̄ (eq. 25; paper 0.5)";
        anti_windup: bool = true, "bool", [0, 1],
            "freeze the error integrators of an axis while its demand is not attainable";
        allocator: AllocatorKind = AllocatorKind::Redistributed, "-", [0, 1],
            "\"pinv\" (B⁺ then clip), \"redistributed\" (clip and re-allocate the rest), \"prioritised\" (redistributed; roll/pitch before yaw when unattainable)";
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_are_section_qualified_in_field_order() {
        let names: Vec<&str> = FtcParams::SPECS.iter().map(|s| s.name).collect();
        assert_eq!(
            names,
            [
                "ftc.lambda1",
                "ftc.lambda2",
                "ftc.k",
                "ftc.anti_windup",
                "ftc.allocator"
            ]
        );
        assert_eq!(RbfParams::SECTION, "observer");
        assert_eq!(RbfParams::SPECS[0].name, "observer.grid_per_axis");
        assert_eq!(
            (RbfParams::SPECS[0].min, RbfParams::SPECS[0].max),
            (1.0, 7.0)
        );
    }

    #[test]
    fn ranges_check_every_element_and_name_the_key() {
        RbfParams::default().validate().unwrap();
        RbfParams::paper().validate().unwrap();
        FtcParams::default().validate().unwrap();
        let mut p = RbfParams::default();
        p.q_lyapunov[2][1] = 2e6;
        let e = p.validate().unwrap_err();
        assert_eq!(e.name, "observer.q_lyapunov");
        assert_eq!(e.key(), "q_lyapunov");
        assert_eq!(e.reason, "2000000 - is outside [-1000000, 1000000]");
        let p = RbfParams {
            gamma: f64::NAN,
            ..RbfParams::default()
        };
        assert_eq!(p.validate().unwrap_err().reason, "must be finite, got NaN");
    }

    #[test]
    fn rules_refuse_a_matrix_that_is_not_spd() {
        let p = RbfParams {
            p_matrix: [[1.0, 2.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            ..RbfParams::default()
        };
        let e = p.validate().unwrap_err();
        assert_eq!(
            e.to_string(),
            "parameter `observer.p_matrix`: must be symmetric positive definite"
        );
    }
}
