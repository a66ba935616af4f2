//! Diagnosis parameters: every threshold of [`super`] with its meaning, unit and default.
//!
//! Inputs: none (plain data, loaded as the `[diagnosis]` section of the parameter file).
//! Output: [`DiagnosisParams`] and its [`DIAG_PARAMS`] specs (`diagnosis.<key>`).
//! Units: rad/s² for the actuator channel (the observer's lumped fault f̂), rad/s for the
//! gyro channel, rad for surface angles, s for every time.
//!
//! How the actuator-channel threshold is built (see [`super::residual`]):
//!
//! ```text
//! nominal f̂ ≈ r + ΔD(y) + ΔG(y) + ΔB u,   ‖r‖ ≤ σ,   ΔD = a D, ΔG = g G, ΔB u = c B u,
//!           |a| ≤ ρ_A, |g| ≤ ρ_G, |c| ≤ ρ_B   (D, G: damping and gyroscopic parts of A(y) y)
//! residual  = dist(f̂_lp, {a D + g G + c B u})                            (rad/s²)
//! fault if residual > σ + margin            for hold_s
//!       or residual > strong_ratio (σ + margin) for strong_hold_s
//! ```
//!
//! The second, shorter debounce is for excursions far above the threshold (a hard-over, a
//! large stuck angle): the hold time exists to ride out noise and transients that cross the
//! threshold, and those stay near it.
//!
//! The reported threshold is `‖f̂_lp‖ − residual + σ + margin` (the adaptive threshold on
//! ‖f̂_lp‖; both sides in rad/s²). `margin` covers the estimation noise of f̂ under gyro noise.
//! A second test uses seed 000's ball: the observer error e_m = x̂ − y converges to
//! ‖e_m‖ ≤ r0 = κσ, κ = 2 λmax(P)/λmin(Qₗ); ‖e_m‖ > ball_factor · r0 + ball_noise (held) also detects
//! (faults faster than the network can follow).

use serde::{Deserialize, Serialize};

/// Tolerance on hold-time comparisons (s): sums of `dt_s` carry rounding, so a hold of
/// 0.04 s reached in four steps of 0.01 s must count as reached.
pub const TIME_EPS_S: f64 = 1e-9;

/// Which statistic drives detection in [`super::seed000::Seed000Diagnoser`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DetectorKind {
    /// Structured residual with the adaptive model-uncertainty threshold ([`super::residual`]).
    Residual,
    /// Seed 003's fault indicator d(k) on f̂ ([`super::indicator`]).
    Indicator,
}

/// Diagnosis parameters. Every field is documented with its meaning; see [`DIAG_PARAMS`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DiagnosisParams {
    /// Detection statistic.
    pub detector: DetectorKind,
    /// Disturbance bound σ (‖r‖ ≤ σ, rad/s²) assumed by the thresholds and r0.
    pub sigma_rad_s2: f64,
    /// Margin for the estimation noise of the low-passed f̂ (rad/s²).
    pub margin_rad_s2: f64,
    /// Relative model error ρ_A on the rate-damping part `I⁻¹ D y` of A(y) y (0.2 = 20 %).
    pub rel_error_a: f64,
    /// Relative model error ρ_G on the gyroscopic part `−I⁻¹ (y × I y)` of A(y) y (0.2 = 20 %;
    /// a common factor on the whole inertia leaves this part exact, unequal errors on its
    /// entries do not).
    pub rel_error_gyro: f64,
    /// Relative model error ρ_B on B u (0.2 = 20 %).
    pub rel_error_b: f64,
    /// Time constant of the low-pass on f̂ and on the uncertainty terms (s).
    pub filter_tau_s: f64,
    /// Detection is inhibited for this long after a reset (s): estimator convergence.
    pub arm_s: f64,
    /// Time the residual must stay above threshold before a detection (s).
    pub hold_s: f64,
    /// A residual this many times the threshold's floor (σ + margin) is a strong excursion…
    pub strong_ratio: f64,
    /// …and detects after this shorter hold (s; ≤ hold_s).
    pub strong_hold_s: f64,
    /// Time the residual must stay below `exit_ratio` × threshold before a detection clears (s).
    pub clear_s: f64,
    /// Hysteresis: a detection clears below this fraction of the threshold.
    pub exit_ratio: f64,
    /// Factor on seed 000's ball radius r0 = κσ for the ‖e_m‖ test (0 disables the test).
    pub ball_factor: f64,
    /// Added to ball_factor · r0 (rad/s): r0 bounds the error that the disturbance causes,
    /// not gyro noise, which e_m = x̂ − y carries directly (0.02 ≈ 4 × ‖n‖ for 0.003 rad/s
    /// per-axis noise).
    pub ball_noise_rad_s: f64,
    /// Time constant of the exponentially weighted isolation window (s).
    pub isolation_window_s: f64,
    /// The isolation window takes samples for this long after an excursion begins (s); the
    /// verdict then holds until the excursion ends. The signature is f̂ minus its value before
    /// the excursion, so the model error's drift with the manoeuvre (and with the FTC's
    /// reaction) grows in it with time; long enough for the command to move (classification),
    /// short of that drift. Set against the full suite's fault flights (`mavftc bench --suite
    /// arena/suites/full_faults.toml --methods rbf --set diagnosis.isolation_settle_s=S`):
    /// isolation / classification 97.5 / 87.3 % without settling, 98.4 / 88.5 % at 1 s;
    /// 0.7 s: 98.6 / 80.9 %, 2 s: 97.6 / 87.4 %.
    pub isolation_settle_s: f64,
    /// Least fraction of the fault signature's energy that one surface hypothesis must explain
    /// (a lower bar applies to a signature of fixed direction: see `diagnose::isolate`).
    pub isolation_fit: f64,
    /// Stuck angle within this of 0 (rad) is reported as float (same signature).
    pub float_tol_rad: f64,
    /// Stuck angle beyond this fraction of the surface limit is reported as hard-over.
    pub hardover_frac: f64,
    /// Loss of effectiveness is chosen over stuck only when its fit residual is below this
    /// fraction of the stuck fit's (a near-constant command fits both; stuck is preferred).
    pub loe_ratio: f64,
    /// Time constant of the low-pass on the gyro − attitude-rate discrepancy (s).
    pub gyro_tau_s: f64,
    /// Gyro bias threshold per axis (rad/s).
    pub gyro_bias_rad_s: f64,
    /// Time the discrepancy must stay above threshold (s).
    pub gyro_hold_s: f64,
    /// Window over which the discrepancy's slope is fitted for drift (s).
    pub gyro_drift_window_s: f64,
    /// Slope above which a gyro fault is classified as drift (rad/s²).
    pub gyro_drift_rad_s2: f64,
    /// Seed 003 indicator window L1 (samples).
    pub indicator_window: usize,
    /// Seed 003 nominal variance P̄ of each f̂ component ((rad/s²)²).
    pub indicator_var: f64,
    /// Seed 003 threshold β on d(k).
    pub indicator_beta: f64,
    /// PX4 FD_FAIL_R: roll beyond this is an attitude failure (rad).
    pub px4_fail_roll_rad: f64,
    /// PX4 FD_FAIL_P: pitch beyond this is an attitude failure (rad).
    pub px4_fail_pitch_rad: f64,
    /// PX4 FD_FAIL_R_TTRI / FD_FAIL_P_TTRI: time beyond the limit before triggering (s).
    pub px4_fail_hold_s: f64,
    /// Supervisor: time a detection must persist in CONFIRMED before COMPENSATING (s).
    pub compensate_after_s: f64,
    /// Supervisor: unattained fraction of the virtual command entering DEGRADED.
    pub degraded_enter: f64,
    /// Supervisor: unattained fraction below which DEGRADED is left.
    pub degraded_exit: f64,
    /// Supervisor: hold time of the DEGRADED enter/exit conditions (s).
    pub degraded_hold_s: f64,
    /// Supervisor: time without detection before a fault state returns to NOMINAL (s).
    pub recover_s: f64,
}

impl Default for DiagnosisParams {
    /// Defaults and why:
    /// - σ = 0.2 rad/s²: the largest turbulence level of the arena suites (seed 000's 0.5 is
    ///   a proof bound; with it only faults above ≈ 0.8 rad/s² are detectable).
    /// - margin 0.12 rad/s²: on top of σ, the estimation noise of f̂_lp that is not
    ///   disturbance; the arena's nominal hours measure the false-alarm rate it gives.
    /// - ρ_A = ρ_G = ρ_B = 0.2: the arena's model mismatch (±20 % on the damping part of A y
    ///   and on B u; ρ_G for unequal inertia errors, which the arena does not draw).
    /// - τ = 20 ms, hold 40 ms, strong excursions (3 × σ + margin) 10 ms. History: τ = 50 ms
    ///   was chosen while f̂ rang at 10-20 Hz (first the explicit Euler weight update, then the
    ///   almost undamped weight loop of the paper's Qₗ; see `estimate::rbf`); then τ = 30 ms
    ///   cost stuck-surface isolation (100 → 90 % on the quick suite). With the damped
    ///   observer (Qₗ = 100 P), on 2026-12-13: quick suite τ 50 → 30 → 20 ms gives median
    ///   99 → 90 → 82 ms, hard-over 116 → 103 → 95 ms, isolation 99 % throughout
    ///   (`mavftc bench --suite quick --methods rbf --set diagnosis.filter_tau_s=T`); 3000
    ///   nominal minutes at ±20 % mismatch with τ = 20 ms: 0 false alarms
    ///   (`mavftc bench --suite arena/suites/nominal20.toml --methods rbf`); the full suite's
    ///   figures are in the README.
    /// - armed 2 s after reset: the RBF weights start at 0 and the loop rings for ≈ 1 s.
    /// - clear after 1 s below 80 % of the threshold (hysteresis).
    /// - r0 factor 1: seed 000's ball as is.
    /// - isolation window 0.15 s and fit 0.8: a single-surface signature explains > 95 % of the
    ///   f̂ energy in clean runs; mismatch and disturbance eat the rest (a lower bar for
    ///   signatures of fixed direction: `diagnose::isolate`).
    /// - float within 0.03 rad of 0, hard-over beyond 90 % of the limit; LOE only when it fits
    ///   twice as well as a stuck surface (loe_ratio 0.5).
    /// - gyro: τ 50 ms, 0.025 rad/s for 60 ms (half the smallest target bias 0.05 rad/s);
    ///   drift if the slope over 1 s exceeds 0.02 rad/s².
    /// - indicator: L1 = 100 samples, P̄ = 0.01 (rad/s²)², β = 8 (d is 2·KL of the window's
    ///   Gaussian from the nominal one; see [`super::indicator`]).
    /// - PX4: FD_FAIL_R = FD_FAIL_P = 60°, FD_FAIL_R_TTRI = FD_FAIL_P_TTRI = 0.3 s.
    /// - supervisor: compensating 0.2 s after confirmation; DEGRADED when more than 20 % of
    ///   the virtual command is unattained for 0.5 s, left below 10 % for 0.5 s;
    ///   NOMINAL again after 2 s without detection.
    fn default() -> Self {
        Self {
            detector: DetectorKind::Residual,
            sigma_rad_s2: 0.2,
            margin_rad_s2: 0.12,
            rel_error_a: 0.2,
            rel_error_gyro: 0.2,
            rel_error_b: 0.2,
            filter_tau_s: 0.02,
            arm_s: 2.0,
            hold_s: 0.04,
            strong_ratio: 3.0,
            strong_hold_s: 0.01,
            clear_s: 1.0,
            exit_ratio: 0.8,
            ball_factor: 1.0,
            ball_noise_rad_s: 0.02,
            isolation_window_s: 0.15,
            isolation_settle_s: 1.0,
            isolation_fit: 0.8,
            float_tol_rad: 0.03,
            hardover_frac: 0.9,
            loe_ratio: 0.5,
            gyro_tau_s: 0.05,
            gyro_bias_rad_s: 0.025,
            gyro_hold_s: 0.06,
            gyro_drift_window_s: 1.0,
            gyro_drift_rad_s2: 0.02,
            indicator_window: 100,
            indicator_var: 0.01,
            indicator_beta: 8.0,
            px4_fail_roll_rad: 60f64.to_radians(),
            px4_fail_pitch_rad: 60f64.to_radians(),
            px4_fail_hold_s: 0.3,
            compensate_after_s: 0.2,
            degraded_enter: 0.2,
            degraded_exit: 0.1,
            degraded_hold_s: 0.5,
            recover_s: 2.0,
        }
    }
}

/// Why a parameter set was refused; names the key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("parameter `diagnosis.{key}`: {reason}")]
pub struct DiagnosisParamsError {
    pub key: &'static str,
    pub reason: String,
}

macro_rules! p {
    ($name:expr, $unit:expr, $min:expr, $max:expr, $doc:expr) => {
        crate::params::ParamSpec {
            name: $name,
            unit: $unit,
            min: $min as f64,
            max: $max as f64,
            doc: $doc,
        }
    };
}

/// Every diagnosis parameter (`diagnosis.<key>`), in field order.
pub const DIAG_PARAMS: &[crate::params::ParamSpec] = &[
    p!(
        "diagnosis.detector",
        "-",
        0,
        1,
        "\"residual\" (structured residual, adaptive threshold) or \"indicator\" (seed 003 d(k))"
    ),
    p!(
        "diagnosis.sigma_rad_s2",
        "rad/s²",
        0.0,
        100.0,
        "disturbance bound σ (‖r‖ ≤ σ) used by the threshold and r0 = κσ"
    ),
    p!(
        "diagnosis.margin_rad_s2",
        "rad/s²",
        0.0,
        100.0,
        "margin for the estimation noise of the low-passed f̂"
    ),
    p!(
        "diagnosis.rel_error_a",
        "-",
        0.0,
        2.0,
        "relative model error ρ_A on the rate-damping part I⁻¹ D y of A(y) y"
    ),
    p!(
        "diagnosis.rel_error_gyro",
        "-",
        0.0,
        2.0,
        "relative model error ρ_G on the gyroscopic part −I⁻¹ (y × I y) of A(y) y"
    ),
    p!(
        "diagnosis.rel_error_b",
        "-",
        0.0,
        2.0,
        "relative model error ρ_B on B u"
    ),
    p!(
        "diagnosis.filter_tau_s",
        "s",
        0.0,
        10.0,
        "low-pass time constant on f̂ and the uncertainty terms"
    ),
    p!("diagnosis.arm_s", "s", 0.0, 600.0, "detection inhibited this long after a reset (estimator convergence; RBF weights start at 0)"),
    p!(
        "diagnosis.hold_s",
        "s",
        0.0,
        10.0,
        "residual above threshold this long before detection (debounce)"
    ),
    p!(
        "diagnosis.strong_ratio",
        "-",
        1.0,
        1e3,
        "a residual above this many times σ + margin is a strong excursion (shorter debounce)"
    ),
    p!(
        "diagnosis.strong_hold_s",
        "s",
        0.0,
        10.0,
        "debounce of a strong excursion (s; must be ≤ hold_s)"
    ),
    p!(
        "diagnosis.clear_s",
        "s",
        0.0,
        100.0,
        "residual below exit_ratio × threshold this long before the detection clears"
    ),
    p!(
        "diagnosis.exit_ratio",
        "-",
        0.0,
        1.0,
        "hysteresis: fraction of the threshold below which a detection clears"
    ),
    p!(
        "diagnosis.ball_noise_rad_s",
        "rad/s",
        0.0,
        10.0,
        "added to ball_factor · r0 for the ‖e_m‖ test: r0 bounds the disturbance's share of e_m, not the gyro noise in it"
    ),
    p!(
        "diagnosis.ball_factor",
        "-",
        0.0,
        100.0,
        "factor on seed 000's ball radius r0 = 2 λmax(P)/λmin(Qₗ) σ for the ‖e_m‖ test; 0 = off"
    ),
    p!(
        "diagnosis.isolation_window_s",
        "s",
        1e-3,
        100.0,
        "time constant of the exponentially weighted isolation window"
    ),
    p!(
        "diagnosis.isolation_settle_s",
        "s",
        1e-3,
        1e3,
        "the isolation window takes samples for this long after an excursion begins, then its verdict holds until the excursion ends; ≥ isolation_window_s"
    ),
    p!(
        "diagnosis.isolation_fit",
        "-",
        0.0,
        1.0,
        "least fraction of the fault-signature energy one surface must explain"
    ),
    p!(
        "diagnosis.float_tol_rad",
        "rad",
        0.0,
        1.0,
        "reconstructed stuck angle within this of 0 is reported as float"
    ),
    p!(
        "diagnosis.hardover_frac",
        "-",
        0.0,
        1.0,
        "reconstructed stuck angle beyond this fraction of the limit is hard-over"
    ),
    p!(
        "diagnosis.loe_ratio",
        "-",
        0.0,
        1.0,
        "LOE is chosen over stuck when its fit residual is below this fraction of the stuck fit's"
    ),
    p!(
        "diagnosis.gyro_tau_s",
        "s",
        1e-4,
        10.0,
        "low-pass time constant on the gyro − attitude-rate discrepancy"
    ),
    p!(
        "diagnosis.gyro_bias_rad_s",
        "rad/s",
        1e-6,
        10.0,
        "gyro discrepancy threshold per axis"
    ),
    p!(
        "diagnosis.gyro_hold_s",
        "s",
        0.0,
        10.0,
        "gyro discrepancy above threshold this long before detection"
    ),
    p!(
        "diagnosis.gyro_drift_window_s",
        "s",
        0.01,
        100.0,
        "window of the slope fit that tells drift from bias"
    ),
    p!(
        "diagnosis.gyro_drift_rad_s2",
        "rad/s²",
        0.0,
        100.0,
        "discrepancy slope above which a gyro fault is drift"
    ),
    p!(
        "diagnosis.indicator_window",
        "samples",
        3,
        100000,
        "seed 003 window L1"
    ),
    p!(
        "diagnosis.indicator_var",
        "(rad/s²)²",
        1e-12,
        1e6,
        "seed 003 nominal variance P̄ of each f̂ component"
    ),
    p!(
        "diagnosis.indicator_beta",
        "-",
        0.0,
        1e6,
        "seed 003 threshold β on d(k)"
    ),
    p!(
        "diagnosis.px4_fail_roll_rad",
        "rad",
        0.0,
        3.2,
        "PX4 FD_FAIL_R (default 60°)"
    ),
    p!(
        "diagnosis.px4_fail_pitch_rad",
        "rad",
        0.0,
        3.2,
        "PX4 FD_FAIL_P (default 60°)"
    ),
    p!(
        "diagnosis.px4_fail_hold_s",
        "s",
        0.0,
        60.0,
        "PX4 FD_FAIL_R_TTRI / FD_FAIL_P_TTRI (default 0.3 s)"
    ),
    p!(
        "diagnosis.compensate_after_s",
        "s",
        0.0,
        60.0,
        "supervisor: CONFIRMED → COMPENSATING after the detection persisted this long"
    ),
    p!(
        "diagnosis.degraded_enter",
        "-",
        0.0,
        1.0,
        "supervisor: unattained fraction of the virtual command that enters DEGRADED"
    ),
    p!(
        "diagnosis.degraded_exit",
        "-",
        0.0,
        1.0,
        "supervisor: unattained fraction below which DEGRADED is left (< degraded_enter)"
    ),
    p!(
        "diagnosis.degraded_hold_s",
        "s",
        0.0,
        60.0,
        "supervisor: hold time of the DEGRADED enter/exit conditions"
    ),
    p!(
        "diagnosis.recover_s",
        "s",
        0.0,
        600.0,
        "supervisor: time without detection before returning to NOMINAL"
    ),
];

impl DiagnosisParams {
    /// Check every value against [`DIAG_PARAMS`] and the cross-field rules.
    pub fn validate(&self) -> Result<(), DiagnosisParamsError> {
        let vals: [(&'static str, f64); 36] = [
            ("sigma_rad_s2", self.sigma_rad_s2),
            ("margin_rad_s2", self.margin_rad_s2),
            ("rel_error_a", self.rel_error_a),
            ("rel_error_gyro", self.rel_error_gyro),
            ("rel_error_b", self.rel_error_b),
            ("filter_tau_s", self.filter_tau_s),
            ("arm_s", self.arm_s),
            ("hold_s", self.hold_s),
            ("strong_ratio", self.strong_ratio),
            ("strong_hold_s", self.strong_hold_s),
            ("clear_s", self.clear_s),
            ("exit_ratio", self.exit_ratio),
            ("ball_factor", self.ball_factor),
            ("ball_noise_rad_s", self.ball_noise_rad_s),
            ("isolation_window_s", self.isolation_window_s),
            ("isolation_settle_s", self.isolation_settle_s),
            ("isolation_fit", self.isolation_fit),
            ("float_tol_rad", self.float_tol_rad),
            ("hardover_frac", self.hardover_frac),
            ("loe_ratio", self.loe_ratio),
            ("gyro_tau_s", self.gyro_tau_s),
            ("gyro_bias_rad_s", self.gyro_bias_rad_s),
            ("gyro_hold_s", self.gyro_hold_s),
            ("gyro_drift_window_s", self.gyro_drift_window_s),
            ("gyro_drift_rad_s2", self.gyro_drift_rad_s2),
            ("indicator_window", self.indicator_window as f64),
            ("indicator_var", self.indicator_var),
            ("indicator_beta", self.indicator_beta),
            ("px4_fail_roll_rad", self.px4_fail_roll_rad),
            ("px4_fail_pitch_rad", self.px4_fail_pitch_rad),
            ("px4_fail_hold_s", self.px4_fail_hold_s),
            ("compensate_after_s", self.compensate_after_s),
            ("degraded_enter", self.degraded_enter),
            ("degraded_exit", self.degraded_exit),
            ("degraded_hold_s", self.degraded_hold_s),
            ("recover_s", self.recover_s),
        ];
        for (key, v) in vals {
            let spec = DIAG_PARAMS
                .iter()
                .find(|s| s.name.strip_prefix("diagnosis.") == Some(key));
            if !v.is_finite() {
                return Err(DiagnosisParamsError {
                    key,
                    reason: format!("must be finite, got {v}"),
                });
            }
            if let Some(s) = spec {
                if v < s.min || v > s.max {
                    return Err(DiagnosisParamsError {
                        key,
                        reason: format!("{v} {} is outside [{}, {}]", s.unit, s.min, s.max),
                    });
                }
            }
        }
        if self.isolation_settle_s < self.isolation_window_s {
            return Err(DiagnosisParamsError {
                key: "isolation_settle_s",
                reason: format!(
                    "must be at least isolation_window_s ({} s), got {} s",
                    self.isolation_window_s, self.isolation_settle_s
                ),
            });
        }
        if self.degraded_exit >= self.degraded_enter {
            return Err(DiagnosisParamsError {
                key: "degraded_exit",
                reason: format!(
                    "must be below degraded_enter ({}) for hysteresis, got {}",
                    self.degraded_enter, self.degraded_exit
                ),
            });
        }
        if self.strong_hold_s > self.hold_s {
            return Err(DiagnosisParamsError {
                key: "strong_hold_s",
                reason: format!(
                    "must be ≤ hold_s ({} s): a strong excursion detects no later than a weak one, got {}",
                    self.hold_s, self.strong_hold_s
                ),
            });
        }
        if self.exit_ratio <= 0.0 {
            return Err(DiagnosisParamsError {
                key: "exit_ratio",
                reason: "must be > 0".into(),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_every_field_has_a_spec() {
        DiagnosisParams::default().validate().unwrap();
        let v = toml::Value::try_from(DiagnosisParams::default()).unwrap();
        let keys: Vec<String> = v
            .as_table()
            .unwrap()
            .keys()
            .map(|k| format!("diagnosis.{k}"))
            .collect();
        for k in &keys {
            assert!(
                DIAG_PARAMS.iter().any(|p| &p.name == k),
                "no ParamSpec for {k}"
            );
        }
        for p in DIAG_PARAMS {
            assert!(
                keys.iter().any(|k| k == p.name),
                "ParamSpec {} has no field",
                p.name
            );
        }
    }

    #[test]
    fn bad_values_name_the_key() {
        let p = DiagnosisParams {
            hold_s: -1.0,
            ..Default::default()
        };
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .contains("diagnosis.hold_s"));
        let p = DiagnosisParams {
            sigma_rad_s2: f64::NAN,
            ..Default::default()
        };
        assert!(p.validate().unwrap_err().to_string().contains("finite"));
        let p = DiagnosisParams {
            degraded_exit: 0.5,
            ..Default::default()
        };
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .contains("degraded_exit"));
        let e = toml::from_str::<DiagnosisParams>("bogus = 1")
            .unwrap_err()
            .to_string();
        assert!(e.contains("bogus"), "{e}");
    }
}
