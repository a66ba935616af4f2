//! Parameter specs and the numerical core's parameter sets (observer, FTC).
//!
//! A [`ParamSpec`] names one tunable (`section.key`), its unit, its inclusive range and a doc
//! line; the parameter file loader validates every value against it at start-up.

use crate::Mat3;
use serde::{Deserialize, Serialize};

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

/// RBF adaptive observer parameters (seed 000 eqs. 9-19).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RbfParams {
    pub grid_per_axis: usize,
    pub centre_span_rad_s: f64,
    pub width_rad_s: f64,
    pub gamma: f64,
    pub weight_bound: f64,
    pub p_matrix: [[f64; 3]; 3],
    pub q_lyapunov: [[f64; 3]; 3],
}

impl RbfParams {
    /// The paper's P.
    pub const PAPER_P: [[f64; 3]; 3] = [[49.0, 7.0, 0.0], [7.0, 50.0, 7.0], [0.0, 7.0, 50.0]];
    /// The paper's Qₗ.
    pub const PAPER_QL: [[f64; 3]; 3] =
        [[300.0, 20.0, 10.0], [20.0, 60.0, 0.0], [10.0, 0.0, 300.0]];
    /// The default Qₗ = 100 P (see [`RbfParams::default`]).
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
}

impl Default for RbfParams {
    /// Defaults: the paper's P; Qₗ = 100 P (below); N = 27 nodes on a 3×3×3 grid over ±0.5 rad/s with
    /// width 1 rad/s (residuals stay well inside ±0.5 rad/s, so every node is active and the
    /// network behaves as a smooth adaptive approximator around e_m = 0);
    /// M_w = 100 (‖Ŵ‖ needed for |f| ≈ 3 rad/s² with these nodes is ≈ 1; the bound only
    /// catches divergence).
    ///
    /// γ differs from the paper (0.01 → 10). With γ = 0.01 the weight loop is far slower than
    /// the 2 rad/s fault of §5 and f̂ lags it (fault RMSE ≈ 0.5-0.65 rad/s², see the README's
    /// reproduction table, which reports both settings). The fault RMSE falls as γ grows
    /// (0.20 at γ = 2, ≈ 0.10 at γ = 8, 0.09 at γ = 50, where f̂ follows f + r and the error is
    /// the disturbance's own RMS: the observer cannot tell r from f). γ = 10 meets the 0.15
    /// target with margin while amplifying gyro noise less than larger values; it holds across
    /// seeds and for dt up to 4 ms. Measured with
    /// `mavftc reproduce cao2019 --json --set observer.gamma=G`.
    ///
    /// Qₗ differs from the paper (`PAPER_QL`) for the same reason: at γ = 10 the paper's Qₗ
    /// leaves the weight loop almost undamped (damping ratio 0.004-0.02 at ≈ 12 Hz; see
    /// `estimate::rbf`), and f̂ rings on gyro noise and model mismatch. `Qₗ = 100 P` solves
    /// eq. 11 with H = ½ P⁻¹ Qₗ = 50 I (damping ratio ≈ 0.3-0.4). Measured on the arena
    /// (`mavftc bench --suite full`, figures in the README): the two false alarms of the
    /// paper's Qₗ in 100 nominal hours go to 0 and isolation rises; the reproduction keeps
    /// fault RMSE ≤ 0.1 rad/s² with a smaller (still ≥ 60) tracking ratio. The seed-000 ball
    /// r0 = 2 λmax(P)/λmin(Qₗ) σ shrinks with it (0.41 → 0.006 rad/s at σ = 0.2), which is
    /// why the diagnosis adds `diagnosis.ball_noise_rad_s` to it.
    fn default() -> Self {
        Self {
            grid_per_axis: 3,
            centre_span_rad_s: 0.5,
            width_rad_s: 1.0,
            gamma: 10.0,
            weight_bound: 100.0,
            p_matrix: Self::PAPER_P,
            q_lyapunov: Self::DEFAULT_QL,
        }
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

/// Robust FTC parameters (seed 000 eqs. 23-25).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FtcParams {
    pub lambda1: f64,
    pub lambda2: f64,
    pub k: f64,
    pub anti_windup: bool,
    pub allocator: AllocatorKind,
}

impl Default for FtcParams {
    fn default() -> Self {
        Self {
            lambda1: 5.0,
            lambda2: 5.0,
            k: 0.5,
            anti_windup: true,
            allocator: AllocatorKind::Redistributed,
        }
    }
}
