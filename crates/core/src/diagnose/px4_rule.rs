//! Baseline: PX4 FailureDetector-style attitude rule.
//!
//! Input per step: the attitude (Euler ZYX, rad) of the [`DiagnosisInput`] and `dt_s`; the
//! estimate is ignored. Output: a [`Diagnosis`] that is detected once |roll| > FD_FAIL_R or
//! |pitch| > FD_FAIL_P has held for FD_FAIL_R_TTRI / FD_FAIL_P_TTRI (defaults 60°, 60°, 0.3 s
//! as PX4's), and stays detected while the condition lasts (PX4 latches the attitude failure
//! flag until disarm; here it is released when the attitude is back inside the limits, with
//! the same hold, so that the bench can count distinct alarms). A detection is
//! [`Element::Unknown`] / [`FaultClass::Additive`] (flag ADDITIVE): the rule cannot isolate.
//! Without attitude the rule never detects. `residual_norm` is max(|φ|/φ_max, |θ|/θ_max) and
//! the threshold 1.

use super::params::{DiagnosisParams, TIME_EPS_S};
use super::{flags, Diagnoser, Diagnosis, DiagnosisInput, Element, FaultClass};

#[derive(Debug, Clone)]
pub struct Px4AttitudeRule {
    roll_max_rad: f64,
    pitch_max_rad: f64,
    hold_s: f64,
    above_s: f64,
    below_s: f64,
    detected: bool,
}

impl Px4AttitudeRule {
    pub fn new(p: &DiagnosisParams) -> Self {
        Self {
            roll_max_rad: p.px4_fail_roll_rad,
            pitch_max_rad: p.px4_fail_pitch_rad,
            hold_s: p.px4_fail_hold_s,
            above_s: 0.0,
            below_s: 0.0,
            detected: false,
        }
    }
}

impl Diagnoser for Px4AttitudeRule {
    fn name(&self) -> &'static str {
        "px4"
    }

    /// The attitude rule has no model: nothing to schedule.
    fn set_condition(&mut self, _condition: &crate::model::FlightCondition) {}

    fn reset(&mut self) {
        self.above_s = 0.0;
        self.below_s = 0.0;
        self.detected = false;
    }

    fn step(&mut self, input: &DiagnosisInput, dt_s: f64) -> Diagnosis {
        let mut out = Diagnosis::default();
        let Some(e) = input.attitude_rad else {
            return out;
        };
        let ratio = (e[0].abs() / self.roll_max_rad).max(e[1].abs() / self.pitch_max_rad);
        out.residual_norm = ratio;
        out.threshold = 1.0;
        if ratio > 1.0 {
            self.above_s += dt_s;
            self.below_s = 0.0;
            if self.above_s >= self.hold_s - TIME_EPS_S {
                self.detected = true;
            }
        } else {
            self.above_s = 0.0;
            if self.detected {
                self.below_s += dt_s;
                if self.below_s >= self.hold_s - TIME_EPS_S {
                    self.detected = false;
                }
            }
        }
        if self.detected {
            out.detected = true;
            out.element = Some(Element::Unknown);
            out.class = Some(FaultClass::Additive);
            out.flags = flags::ADDITIVE;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimate::Estimate;
    use crate::{SurfaceVec, Vec3};

    #[test]
    fn triggers_after_the_hold_time() {
        let mut r = Px4AttitudeRule::new(&DiagnosisParams::default());
        let est = Estimate::default();
        let dt = 0.01;
        let mut first = None;
        for k in 0..100 {
            let roll = if k >= 10 { 61f64.to_radians() } else { 0.0 };
            let inp = DiagnosisInput {
                t_s: k as f64 * dt,
                estimate: &est,
                gyro_rad_s: Vec3::zeros(),
                surfaces_rad: SurfaceVec::zeros(),
                attitude_rad: Some(Vec3::new(roll, 0.0, 0.0)),
            };
            if r.step(&inp, dt).detected && first.is_none() {
                first = Some(k);
            }
        }
        // Above from step 10; 0.3 s = 30 steps of hold → detected at step 39.
        assert_eq!(first, Some(39));
        let inp = DiagnosisInput {
            t_s: 0.0,
            estimate: &est,
            gyro_rad_s: Vec3::zeros(),
            surfaces_rad: SurfaceVec::zeros(),
            attitude_rad: None,
        };
        r.reset();
        assert!(!r.step(&inp, dt).detected);
    }
}
