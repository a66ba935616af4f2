//! Parameters of `mavftc identify` (the `[identify]` section), declared once with
//! [`crate::param_set!`]: name, unit, range, default and doc; validated once by
//! [`IdentifyParams::validate`] before a fit.
//!
//! Inputs: TOML / `--set identify.<key>=…`. Output: [`IdentifyParams`]. Contract: every
//! number finite and inside its range; `lag_grid_max_s ≥ lag_grid_step_s` when the lag is fitted.

use crate::params::ParamError;

crate::param_set! {
    /// How a nominal flight log is turned into the normalised angular-acceleration model.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct IdentifyParams in "identify"
        validate: [Self::check_ranges, Self::rules] -> ParamError
    {
        steady_specific_force: bool = false, "bool", [0, 1],
            "regress on the steady-flight specific force (g sinθ, rV − g sinφ cosθ, −qV − g cosφ cosθ) from ATTITUDE, the gyro and the airspeed instead of the accelerometer, and write specific_force_source = \"steady_flight\": an airframe for links that send no HIGHRES_IMU / SCALED_IMU (the log identified must still have them, for the gyro); a template that already says steady_flight is identified that way either way";
        min_airspeed_fraction: f64 = 0.6, "-", [0.05, 2.0],
            "in-flight floor: samples with airspeed below this fraction of V0 are not used";
        window_half_s: f64 = 0.06, "s", [0.001, 2.0],
            "half width of the centred Savitzky-Golay window (quadratic) in time: h = round(window_half_s / median sample interval) samples, at least 1 (3 samples at 50 Hz, 15 at 250 Hz: the same smoothing, -3 dB near 4 Hz, whatever the telemetry rate)";
        window_half_samples: usize = 0, "samples", [0, 500],
            "half width h of the window in samples (2h+1 samples); 0: from window_half_s";
        fit_lag: bool = true, "bool", [0, 1],
            "choose the servo lag by a grid on the fit segment (false: template lag_s)";
        lag_grid_step_s: f64 = 0.01, "s", [0.001, 1.0],
            "step of the servo-lag grid";
        lag_grid_max_s: f64 = 0.2, "s", [0.0, 2.0],
            "largest servo lag tried (the grid starts at 0)";
        fit_delay: bool = true, "bool", [0, 1],
            "choose the servo transport delay by a grid on the fit segment (false: template delay_s)";
        delay_grid_step_s: f64 = 0.01, "s", [0.001, 0.25],
            "step of the servo-delay grid";
        delay_grid_max_s: f64 = 0.1, "s", [0.0, 0.25],
            "largest servo delay tried (the grid starts at 0; below one step: 0 alone)";
        huber_k: f64 = 1.345, "sigma", [0.5, 10.0],
            "Huber threshold in robust standard deviations (MAD x 1.4826)";
        irls_iterations: usize = 10, "-", [1, 100],
            "iterations of the iteratively reweighted (Huber) least squares";
        holdout_block_s: f64 = 10.0, "s", [0.5, 600.0],
            "length of the interleaved blocks that split fit and held-out data";
        holdout_every: usize = 3, "blocks", [2, 100],
            "every n-th block (the last of each n) is held out, never fitted";
        min_rate_excitation_rad_s: f64 = 0.02, "rad/s", [0.0, 10.0],
            "a rate-damping column needs this standard deviation (scaled rate) to be fitted";
        min_surface_excitation_rad: f64 = 0.005, "rad", [0.0, 1.0],
            "a surface column needs this standard deviation (scaled deflection) to be fitted";
        min_accel_excitation_m_s2: f64 = 0.2, "m/s^2", [0.0, 100.0],
            "a specific-force column needs this standard deviation to be fitted";
        max_vif: f64 = 30.0, "-", [1.0, 1e12],
            "variance inflation above which the weaker of collinear columns keeps its template value";
        min_samples: usize = 200, "samples", [10, 100000000],
            "fewest in-flight fit samples accepted";
        kept_relative_sigma: f64 = 0.5, "-", [0.0, 10.0],
            "sigma written for a template-kept parameter whose template has no sigma (x |value|)";
    }
}

impl IdentifyParams {
    /// The Savitzky-Golay half width h (samples) for samples `median_step_s` apart.
    pub fn half_window(&self, median_step_s: f64) -> usize {
        if self.window_half_samples > 0 {
            return self.window_half_samples;
        }
        if !(median_step_s > 0.0 && median_step_s.is_finite()) {
            return 1;
        }
        ((self.window_half_s / median_step_s).round() as usize).max(1)
    }

    /// Cross-field rule: a fitted lag grid has at least its 0 and one more point.
    pub fn rules(&self) -> Result<(), ParamError> {
        if self.fit_lag && self.lag_grid_max_s < self.lag_grid_step_s {
            return Err(ParamError {
                name: "identify.lag_grid_max_s",
                reason: "must be >= identify.lag_grid_step_s when identify.fit_lag is on".into(),
            });
        }
        Ok(())
    }

    /// The servo lags tried (s): 0, step, 2·step, … ≤ max; the template's alone when not fitted.
    pub fn lag_grid_s(&self, template_lag_s: f64) -> Vec<f64> {
        if !self.fit_lag {
            return vec![template_lag_s];
        }
        let n = (self.lag_grid_max_s / self.lag_grid_step_s + 1e-9).floor() as usize;
        (0..=n).map(|k| k as f64 * self.lag_grid_step_s).collect()
    }

    /// The servo delays tried (s): 0, step, 2·step, … ≤ max; the template's alone when not
    /// fitted.
    pub fn delay_grid_s(&self, template_delay_s: f64) -> Vec<f64> {
        if !self.fit_delay {
            return vec![template_delay_s];
        }
        let n = (self.delay_grid_max_s / self.delay_grid_step_s + 1e-9).floor() as usize;
        (0..=n).map(|k| k as f64 * self.delay_grid_step_s).collect()
    }
}
