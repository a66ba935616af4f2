//! Validation of a parsed suite: every key's range, with the key named in the refusal.

use super::{FaultKind, Suite, SuiteError};

/// A key of the suite and why its value was refused (before the origin is known).
struct Refusal {
    key: String,
    reason: String,
}

fn bad(key: &str, reason: String) -> Refusal {
    Refusal {
        key: key.into(),
        reason,
    }
}

impl Suite {
    pub(super) fn validate(&self, origin: &str) -> Result<(), SuiteError> {
        self.validate_times()
            .and_then(|()| self.validate_levels())
            .and_then(|()| self.validate_faults())
            .map_err(|Refusal { key, reason }| SuiteError::Invalid {
                origin: origin.into(),
                key,
                reason,
            })
    }

    /// dt, durations, the non-empty lists and the onsets: the first refusal.
    fn validate_times(&self) -> Result<(), Refusal> {
        if !(self.dt_s.is_finite() && self.dt_s >= 1e-4 && self.dt_s <= 0.01) {
            return Err(bad(
                "dt_s",
                format!("must be in [1e-4, 0.01] s, got {}", self.dt_s),
            ));
        }
        if !(self.max_delay_s.is_finite() && self.max_delay_s > 0.0) {
            return Err(bad(
                "max_delay_s",
                format!("must be finite and > 0 s, got {}", self.max_delay_s),
            ));
        }
        for (k, v) in [
            ("fault_duration_s", self.fault_duration_s),
            ("nominal_duration_s", self.nominal_duration_s),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 3600.0) {
                return Err(bad(k, format!("must be in (0, 3600] s, got {v}")));
            }
        }
        for (k, v) in [
            ("seeds", self.seeds.len()),
            ("sigma_rad_s2", self.sigma_rad_s2.len()),
            ("gyro_noise_rad_s", self.gyro_noise_rad_s.len()),
            ("mismatch", self.mismatch.len()),
            ("manoeuvres", self.manoeuvres.len()),
            (
                "nominal_manoeuvres",
                self.nominal_manoeuvres.as_ref().map_or(1, |v| v.len()),
            ),
        ] {
            if v == 0 {
                return Err(bad(k, "must not be empty".into()));
            }
        }
        if !self.faults.is_empty() && self.onset_s.is_empty() {
            return Err(bad(
                "onset_s",
                "must not be empty when faults are given".into(),
            ));
        }
        if !(self.calibration_s.is_finite()
            && self.calibration_s >= 0.0
            && self.calibration_s < self.nominal_duration_s)
        {
            return Err(bad(
                "calibration_s",
                format!(
                    "must be in [0, nominal_duration_s = {}) s, got {}",
                    self.nominal_duration_s, self.calibration_s
                ),
            ));
        }
        for &o in &self.onset_s {
            if o < self.calibration_s {
                return Err(bad(
                    "onset_s",
                    format!(
                        "{o} s is inside the calibration window (calibration_s = {} s)",
                        self.calibration_s
                    ),
                ));
            }
            if !(o.is_finite() && o >= 0.0 && o < self.fault_duration_s) {
                return Err(bad(
                    "onset_s",
                    format!(
                        "{o} s must be in [0, fault_duration_s = {})",
                        self.fault_duration_s
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The disturbance, noise and mismatch levels.
    fn validate_levels(&self) -> Result<(), Refusal> {
        for &v in self.sigma_rad_s2.iter().chain(&self.gyro_noise_rad_s) {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(
                    "sigma_rad_s2 / gyro_noise_rad_s",
                    format!("must be finite and >= 0, got {v}"),
                ));
            }
        }
        for &m in &self.mismatch {
            if !(m.is_finite() && (0.0..0.9).contains(&m)) {
                return Err(bad("mismatch", format!("must be in [0, 0.9), got {m}")));
            }
        }
        self.validate_telemetry()
    }

    /// The telemetry rate and latency ranges.
    fn validate_telemetry(&self) -> Result<(), Refusal> {
        let max_hz = 1.0 / self.dt_s;
        if let Some([lo, hi]) = self.telemetry_hz {
            if !(lo.is_finite() && lo > 0.0 && hi >= lo && hi <= max_hz * (1.0 + 1e-9)) {
                return Err(bad(
                    "telemetry_hz",
                    format!("need 0 < lo <= hi <= 1/dt_s = {max_hz} Hz, got [{lo}, {hi}]"),
                ));
            }
        }
        if let Some([lo, hi]) = self.turbulence_wind_6m_m_s {
            if !(lo.is_finite() && lo >= 0.0 && hi >= lo && hi <= 60.0) {
                return Err(bad(
                    "turbulence_wind_6m_m_s",
                    format!("need 0 <= lo <= hi <= 60 m/s, got [{lo}, {hi}]"),
                ));
            }
        }
        if !(0.0..=0.9).contains(&self.turbulence_modulation) {
            return Err(bad(
                "turbulence_modulation",
                format!("must be in [0, 0.9], got {}", self.turbulence_modulation),
            ));
        }
        if !(0.0..=0.05).contains(&self.servo_deadband_rad) {
            return Err(bad(
                "servo_deadband_rad",
                format!("must be in [0, 0.05] rad, got {}", self.servo_deadband_rad),
            ));
        }
        let max_s = (crate::flight::sensor_path::CAPACITY - 1) as f64 * self.dt_s;
        if let Some([lo, hi]) = self.sensor_latency_s {
            if !(lo.is_finite() && lo >= 0.0 && hi >= lo && hi <= max_s) {
                return Err(bad(
                    "sensor_latency_s",
                    format!("need 0 <= lo <= hi <= {max_s} s, got [{lo}, {hi}]"),
                ));
            }
        }
        Ok(())
    }

    /// Every `[[fault]]` group: non-empty, elements in range, magnitudes valid for the kind.
    fn validate_faults(&self) -> Result<(), Refusal> {
        if !(self.warmup_s.is_finite() && (0.0..=3600.0).contains(&self.warmup_s)) {
            return Err(bad(
                "warmup_s",
                format!("must be in [0, 3600] s, got {}", self.warmup_s),
            ));
        }
        for (g, f) in self.faults.iter().enumerate() {
            let key = |k: &str| format!("fault[{g}].{k}");
            if f.magnitudes.is_empty() || f.elements.is_empty() {
                return Err(bad(&key("magnitudes/elements"), "must not be empty".into()));
            }
            let max_el = if f.kind.is_gyro() { 2 } else { 7 };
            if let Some(&e) = f.elements.iter().find(|&&e| e > max_el) {
                return Err(bad(
                    &key("elements"),
                    format!("{e} is out of range 0..={max_el}"),
                ));
            }
            for &m in &f.magnitudes {
                let ok = m.is_finite()
                    && match f.kind {
                        FaultKind::Loe => (0.0..=1.0).contains(&m),
                        FaultKind::HardOver => m != 0.0,
                        _ => true,
                    };
                if !ok {
                    return Err(bad(
                        &key("magnitudes"),
                        format!("{m} is not valid for {}", f.kind.name()),
                    ));
                }
            }
        }
        Ok(())
    }
}
