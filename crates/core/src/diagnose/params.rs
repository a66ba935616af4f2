//! Diagnosis parameters: every threshold of [`super`] with its meaning, unit and default.
//!
//! Inputs: none (plain data, loaded as the `[diagnosis]` section of the parameter file).
//! Output: [`DiagnosisParams`] (declared with [`crate::param_set!`]: struct, defaults, its
//! specs [`DiagnosisParams::SPECS`] = [`DIAG_PARAMS`] named `diagnosis.<key>`, and
//! [`DiagnosisParams::validate`]: ranges, then the cross-field rules of
//! [`DiagnosisParams::rules`]; errors are [`DiagnosisParamsError`]).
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
//! With `noise_adapt` (off by default; the companion turns it on beside a real autopilot,
//! `companion.floor`) the floor is per axis, `σ_i = max(σ, noise_k · s_i) + margin`
//! with s_i the learnt nominal RMS of f̂_lp on axis i, and the residual is measured in units
//! of it (a distance after scaling each axis by 1/σ_i, compared with 1). Off, σ_i = σ + margin
//! on every axis and the test is the one above. Each σ_i is then widened by the servo-lag
//! allowance `|(B u)_i − (B u)_slow,i|`, (B u)_slow the control term through a further
//! first-order lag of `servo_lag_uncertainty_s` (non-zero only while the command moves),
//! and by `model_sigma_k` × the 1-σ band of the airframe's identified uncertainties
//! (`crate::model::sigma`; zero for an airframe without them). While f̂ is out of the set
//! without these allowances they do not grow (the lag part only shrinks, the band is capped at
//! its value when f̂ left the set): a reaction to a fault does not widen them.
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
//!
//! Defaults and why:
//! - noise adaptation off: on the built-in SITL and in the arena the airframe is the plant's
//!   and σ bounds its disturbance; a learnt floor there costs sensitivity to slowly
//!   building faults (a 50 % loss of effectiveness, whose signature grows with the command,
//!   is learnt before it is declared). When on: τ 30 s, k 6, clip 3: the scatter of f̂_lp in nominal flight is heavy-tailed
//!   (turbulence bursts of several × its RMS), so the floor sits k RMS up; 30 s is long
//!   against a detection (≤ 0.25 s) and short against a change of weather; the clip bounds
//!   what one excursion teaches; outside a calibration the learnt RMS rises at most ×2 per
//!   second, so a fault raises its own floor by at most 7 % in the first 0.1 s (an undeclared
//!   fault must not teach the floor faster than it is declared).
//! - servo-lag allowance 0 (off; the companion's adaptive floor uses 50 ms): 50 ms is the
//!   order of a hobby servo's slew over a step of a tenth of its throw (ArduPilot SITL's
//!   0.14 s per 60°).
//! - How these were chosen (dev data: the shared ArduPlane logs; the arena's hard-overs
//!   without the rise limit): `docs/measurements.md`, "ArduPlane SITL".
//! - self-calibration off (`diagnose::selfcal`): on the dev suite with a 60 s warm-up
//!   (`arena/suites/dev_warm.toml`) it detected 4 more of 176 fault runs (within the ±7 of
//!   binomial scatter) with 0 false alarms either way, and it left every verdict of the shared
//!   ArduPlane logs unchanged: it does not win, so it stays off (README, "Self-calibration").
//!   Forgetting 30 s (the floor's τ), updates every 20 ms (≈ τ of f̂'s filter), ρ floor 0.05,
//!   B not learnt (`selfcal_control`: see its doc).
//! - σ = 0.2 rad/s²: the largest turbulence level of the arena suites (seed 000's 0.5 is
//!   a proof bound; with it only faults above ≈ 0.8 rad/s² are detectable).
//! - margin 0.12 rad/s²: on top of σ, the estimation noise of f̂_lp that is not
//!   disturbance; the arena's nominal hours measure the false-alarm rate it gives.
//! - ρ_A = ρ_G = ρ_B = 0.2: the arena's model mismatch (±20 % on the damping part of A y
//!   and on B u; ρ_G for unequal inertia errors, which the arena does not draw).
//! - τ = 20 ms, hold 40 ms, strong excursions (3 × σ + margin) 10 ms: chosen on the arena's
//!   detection delay and false alarms with the damped observer (Qₗ = 100 P).
//! - armed 2 s after reset: the RBF weights start at 0 and the loop rings for ≈ 1 s.
//! - clear after 1 s below 80 % of the threshold (hysteresis).
//! - r0 factor 1: seed 000's ball as is.
//! - isolation window 0.15 s and fit 0.8: a single-surface signature explains most of the
//!   f̂ energy in clean runs; mismatch and disturbance eat the rest (a lower bar for
//!   signatures of fixed direction: `diagnose::isolate`); settling 1 s.
//! - float within 0.03 rad of 0, hard-over beyond 90 % of the limit; LOE only when it fits
//!   twice as well as a stuck surface (loe_ratio 0.5).
//! - gyro: τ 50 ms, 0.025 rad/s for 60 ms (half the smallest target bias 0.05 rad/s);
//!   drift if the slope over 1 s exceeds 0.02 rad/s².
//! - indicator: L1 = 100 samples, P̄ = 0.01 (rad/s²)², β = 8 (d is 2·KL of the window's
//!   Gaussian from the nominal one; see [`super::indicator`]).
//! - PX4: FD_FAIL_R = FD_FAIL_P = 60°, FD_FAIL_R_TTRI = FD_FAIL_P_TTRI = 0.3 s.
//! - supervisor: compensating 0.2 s after confirmation; DEGRADED when more than 20 % of
//!   the virtual command is unattained for 0.5 s, left below 10 % for 0.5 s;
//!   NOMINAL again after 2 s without detection.
//!
//! The measurements behind τ, hold and `isolation_settle_s`, with the commands that rerun
//! them, are in `docs/measurements.md`.

use crate::params::{ParamError, ParamValue};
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

impl ParamValue for DetectorKind {}

crate::param_set! {
    /// Diagnosis parameters (the `[diagnosis]` section): see the module documentation for
    /// the threshold they build and the reasons for their defaults.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct DiagnosisParams in "diagnosis"
        validate: [Self::check_ranges, Self::rules] -> DiagnosisParamsError
    {
        detector: DetectorKind = DetectorKind::Residual, "-", [0, 1],
            "\"residual\" (structured residual, adaptive threshold) or \"indicator\" (seed 003 d(k))";
        sigma_rad_s2: f64 = 0.2, "rad/s²", [0.0, 100.0],
            "disturbance bound σ (‖r‖ ≤ σ) used by the threshold and r0 = κσ";
        margin_rad_s2: f64 = 0.12, "rad/s²", [0.0, 100.0],
            "margin for the estimation noise of the low-passed f̂";
        /// The allowance that the data supports: on a real aircraft the nominal scatter of f̂
        /// (unmodelled gusts, thrust, servo dynamics) is a property of the flight, not a
        /// constant; see `diagnose::residual` for the estimator and its freeze.
        noise_adapt: bool = false, "bool", [0, 1],
            "learn each axis's nominal scatter of f̂_lp online (winsorised, exponentially weighted RMS, frozen while a detection stands) and raise that axis's floor to noise_k × it when above σ";
        noise_tau_s: f64 = 30.0, "s", [0.1, 3600.0],
            "time constant of the learnt scatter (well above any detection time, so a fault is not learnt before it is declared)";
        noise_k: f64 = 6.0, "-", [1.0, 100.0],
            "an axis's floor is max(σ, noise_k × its learnt RMS) + margin";
        noise_rise_per_s: f64 = 2.0, "1/s", [1.0, 1000.0],
            "outside calibration the learnt RMS rises at most by this factor per second (a fault cannot teach itself into the floor within a detection time: +7 % in 0.1 s); it falls as fast as the average";
        noise_clip: f64 = 3.0, "-", [1.0, 100.0],
            "one sample enters the learnt scatter clipped at noise_clip × the axis's current floor (an excursion raises it by a bounded amount)";
        /// The servo model (delay, lag) is an approximation: a real servo's rate limit and
        /// filtering make a commanded step arrive later than modelled; this bounds that error
        /// by the change of B u over one further lag, so it is 0 while the command is steady.
        servo_lag_uncertainty_s: f64 = 0.0, "s", [0.0, 1.0],
            "each axis's floor is widened by |B u − B u slowed by one further first-order lag of this time constant|: the servo may be this much slower than modelled (0 = off)";
        /// The airframe's own uncertainties (`mavftc identify` writes the fit's standard errors
        /// and, for a term the log did not excite, the template's allowance); none in a file
        /// without `sigma` keys, so this changes nothing for such an airframe.
        model_sigma_k: f64 = 3.0, "-", [0.0, 10.0],
            "each axis's floor is widened by model_sigma_k × the 1-σ band of the model's prediction that the airframe's sigma keys give at the present rates and deflections (Σ|σ_term × its regressor|); 0 = ignore them";
        /// The learnt model and its covariance: `diagnose::selfcal`. Off by default: on the
        /// dev suite it did not win (README, "Self-calibration").
        self_calibration: bool = false, "bool", [0, 1],
            "in-flight self-calibration: a parameter Kalman filter learns the model's error in the rate damping and the constant moment (and B with selfcal_control) while no excursion, detection or gyro fault stands (and recover_s after); f̂ is judged less the learnt correction, and its covariance band (× model_sigma_k) replaces the fixed ρ_A, which falls to selfcal_rho_floor";
        selfcal_forgetting_s: f64 = 30.0, "s", [1.0, 3600.0],
            "self-calibration forgetting time T_f: the learnt model is a least-squares fit over about this window, so nothing is followed faster (long against a detection, ≤ 3 s)";
        selfcal_update_s: f64 = 0.02, "s", [1e-4, 10.0],
            "self-calibration: least interval between updates (about filter_tau_s: the low-passed f̂ is correlated over it)";
        /// Off: the faults the detector must see are changes of B (a loss of effectiveness
        /// is one), and in closed loop the commands are correlated with the rates, so a
        /// learnt B both confounds the two and cancels part of a fault's signature as the
        /// loop reacts (dev_warm figures: docs/measurements.md, "Self-calibration").
        selfcal_control: bool = false, "bool", [0, 1],
            "self-calibration also learns the control columns of B (then ρ_B too falls to selfcal_rho_floor); off: B keeps its fixed ρ_B";
        selfcal_rho_floor: f64 = 0.05, "-", [0.0, 2.0],
            "with self-calibration, ρ_A (and ρ_B with selfcal_control) of the model-uncertainty set: the relative error the learnt model keeps beside its covariance band (the part a linear fit over T_f cannot follow)";
        rel_error_a: f64 = 0.2, "-", [0.0, 2.0],
            "relative model error ρ_A on the rate-damping part I⁻¹ D y of A(y) y";
        /// A common factor on the whole inertia leaves this part exact, unequal errors on its
        /// entries do not.
        rel_error_gyro: f64 = 0.2, "-", [0.0, 2.0],
            "relative model error ρ_G on the gyroscopic part −I⁻¹ (y × I y) of A(y) y";
        rel_error_b: f64 = 0.2, "-", [0.0, 2.0],
            "relative model error ρ_B on B u";
        filter_tau_s: f64 = 0.02, "s", [0.0, 10.0],
            "low-pass time constant on f̂ and the uncertainty terms";
        arm_s: f64 = 2.0, "s", [0.0, 600.0],
            "detection inhibited this long after a reset (estimator convergence; RBF weights start at 0)";
        hold_s: f64 = 0.04, "s", [0.0, 10.0],
            "residual above threshold this long before detection (debounce)";
        strong_ratio: f64 = 3.0, "-", [1.0, 1e3],
            "a residual above this many times σ + margin is a strong excursion (shorter debounce)";
        strong_hold_s: f64 = 0.01, "s", [0.0, 10.0],
            "debounce of a strong excursion (s; must be ≤ hold_s)";
        clear_s: f64 = 1.0, "s", [0.0, 100.0],
            "residual below exit_ratio × threshold this long before the detection clears";
        exit_ratio: f64 = 0.8, "-", [0.0, 1.0],
            "hysteresis: fraction of the threshold below which a detection clears";
        /// The default 0.02 rad/s is ≈ 4 × ‖n‖ for 0.003 rad/s per-axis gyro noise.
        ball_noise_rad_s: f64 = 0.02, "rad/s", [0.0, 10.0],
            "added to ball_factor · r0 for the ‖e_m‖ test: r0 bounds the disturbance's share of e_m, not the gyro noise in it";
        ball_factor: f64 = 1.0, "-", [0.0, 100.0],
            "factor on seed 000's ball radius r0 = 2 λmax(P)/λmin(Qₗ) σ for the ‖e_m‖ test; 0 = off";
        isolation_window_s: f64 = 0.15, "s", [1e-3, 100.0],
            "time constant of the exponentially weighted isolation window";
        /// The signature is f̂ minus its value before the excursion, so the model error's
        /// drift with the manoeuvre (and with the FTC's reaction) grows in it with time; the
        /// settling is long enough for the command to move (classification), short of that
        /// drift. Measurements: `docs/measurements.md`.
        isolation_settle_s: f64 = 1.0, "s", [1e-3, 1e3],
            "the isolation window takes samples for this long after an excursion begins, then its verdict holds until the excursion ends; ≥ isolation_window_s";
        /// A lower bar applies to a signature of fixed direction: see `diagnose::isolate`.
        isolation_fit: f64 = 0.8, "-", [0.0, 1.0],
            "least fraction of the fault-signature energy one surface must explain";
        /// The decision rule and its thresholds: `diagnose::isolate` (gyro_bias).
        isolation_gyro: bool = true, "bool", [0, 1],
            "gyro-bias hypotheses in the isolator: a gyro axis is blamed when −J(y) e_i b explains the residual clearly better than any surface and that surface still follows its commands (for attitude sources that integrate the gyro)";
        float_tol_rad: f64 = 0.03, "rad", [0.0, 1.0],
            "reconstructed stuck angle within this of 0 is reported as float";
        hardover_frac: f64 = 0.9, "-", [0.0, 1.0],
            "reconstructed stuck angle beyond this fraction of the limit is hard-over";
        /// A near-constant command fits both; stuck is preferred.
        loe_ratio: f64 = 0.5, "-", [0.0, 1.0],
            "LOE is chosen over stuck when its fit residual is below this fraction of the stuck fit's";
        gyro_tau_s: f64 = 0.05, "s", [1e-4, 10.0],
            "low-pass time constant on the gyro − attitude-rate discrepancy";
        gyro_bias_rad_s: f64 = 0.025, "rad/s", [1e-6, 10.0],
            "gyro discrepancy threshold per axis";
        gyro_hold_s: f64 = 0.06, "s", [0.0, 10.0],
            "gyro discrepancy above threshold this long before detection";
        gyro_drift_window_s: f64 = 1.0, "s", [0.01, 100.0],
            "window of the slope fit that tells drift from bias";
        gyro_drift_rad_s2: f64 = 0.02, "rad/s²", [0.0, 100.0],
            "discrepancy slope above which a gyro fault is drift";
        /// The rate-step test and why these values: `diagnose::gyro_step`.
        gyro_step: bool = true, "bool", [0, 1],
            "rate-step test: a jump of the measured rate that no moment made is a gyro bias (needs no attitude); with noise_adapt only on an airframe with identified uncertainties";
        gyro_step_min_rad_s: f64 = 0.05, "rad/s", [1e-4, 10.0],
            "rate-step test: least jump of the unexplained rate that is judged (half the 0.1 rad/s bias the ArduPlane tests inject; 10 × the gyro noise of the SITLs)";
        gyro_step_width_s: f64 = 0.06, "s", [1e-3, 1.0],
            "rate-step test: the jump must be complete within this (an autopilot's gyro filter spreads it over two samples of 20-40 ms telemetry)";
        gyro_step_after_s: f64 = 0.12, "s", [1e-3, 2.0],
            "rate-step test: hold time; for this long after the jump the rate must follow the bias hypothesis";
        gyro_step_tol: f64 = 0.5, "-", [0.0, 10.0],
            "rate-step test: largest misfit (off-axis jump plus deviation from the predicted drift) as a fraction of the jump";
        /// Chosen on the shared logs (dev): docs/measurements.md, "the rate-step test".
        gyro_step_noise_k: f64 = 8.0, "-", [1.0, 100.0],
            "rate-step test with noise_adapt: the jump threshold per axis is max(gyro_step_min_rad_s, this × the learnt mean |jump|)";
        indicator_window: usize = 100, "samples", [3, 100000],
            "seed 003 window L1";
        indicator_var: f64 = 0.01, "(rad/s²)²", [1e-12, 1e6],
            "seed 003 nominal variance P̄ of each f̂ component";
        indicator_beta: f64 = 8.0, "-", [0.0, 1e6],
            "seed 003 threshold β on d(k)";
        px4_fail_roll_rad: f64 = 60f64.to_radians(), "rad", [0.0, 3.2],
            "PX4 FD_FAIL_R (default 60°)";
        px4_fail_pitch_rad: f64 = 60f64.to_radians(), "rad", [0.0, 3.2],
            "PX4 FD_FAIL_P (default 60°)";
        px4_fail_hold_s: f64 = 0.3, "s", [0.0, 60.0],
            "PX4 FD_FAIL_R_TTRI / FD_FAIL_P_TTRI (default 0.3 s)";
        compensate_after_s: f64 = 0.2, "s", [0.0, 60.0],
            "supervisor: CONFIRMED → COMPENSATING after the detection persisted this long";
        degraded_enter: f64 = 0.2, "-", [0.0, 1.0],
            "supervisor: unattained fraction of the virtual command that enters DEGRADED";
        degraded_exit: f64 = 0.1, "-", [0.0, 1.0],
            "supervisor: unattained fraction below which DEGRADED is left (< degraded_enter)";
        degraded_hold_s: f64 = 0.5, "s", [0.0, 60.0],
            "supervisor: hold time of the DEGRADED enter/exit conditions";
        recover_s: f64 = 2.0, "s", [0.0, 600.0],
            "supervisor: time without detection before returning to NOMINAL";
    }
}

/// Every diagnosis parameter (`diagnosis.<key>`), in field order.
pub const DIAG_PARAMS: &[crate::params::ParamSpec] = DiagnosisParams::SPECS;

/// Why a parameter set was refused; names the key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("parameter `diagnosis.{key}`: {reason}")]
pub struct DiagnosisParamsError {
    pub key: &'static str,
    pub reason: String,
}

impl From<ParamError> for DiagnosisParamsError {
    fn from(e: ParamError) -> Self {
        Self {
            key: e.key(),
            reason: e.reason,
        }
    }
}

impl DiagnosisParams {
    /// Cross-field rules (after the ranges): isolation settling ≥ its window, DEGRADED's exit
    /// below its entry, a strong excursion's hold ≤ the normal hold, exit ratio > 0.
    pub fn rules(&self) -> Result<(), DiagnosisParamsError> {
        let refuse = |key: &'static str, reason: String| Err(DiagnosisParamsError { key, reason });
        if self.isolation_settle_s < self.isolation_window_s {
            return refuse(
                "isolation_settle_s",
                format!(
                    "must be at least isolation_window_s ({} s), got {} s",
                    self.isolation_window_s, self.isolation_settle_s
                ),
            );
        }
        if self.degraded_exit >= self.degraded_enter {
            return refuse(
                "degraded_exit",
                format!(
                    "must be below degraded_enter ({}) for hysteresis, got {}",
                    self.degraded_enter, self.degraded_exit
                ),
            );
        }
        if self.strong_hold_s > self.hold_s {
            return refuse(
                "strong_hold_s",
                format!(
                    "must be ≤ hold_s ({} s): a strong excursion detects no later than a weak one, got {}",
                    self.hold_s, self.strong_hold_s
                ),
            );
        }
        if self.exit_ratio <= 0.0 {
            return refuse("exit_ratio", "must be > 0".into());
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
