//! The [`Diagnosis`] a verdict fills: a gyro detection (the attitude monitor's, the rate-step
//! test's or the isolator's gyro hypothesis) and the flags of a surface fault's class.
//!
//! Inputs: a [`GyroOut`], a [`GyroStepOut`], a [`GyroVerdict`] or a [`FaultClass`]. Output: the
//! diagnosis's element, class, flags, magnitude (rad/s for a bias, rad/s² for a drift) and the
//! per-axis gyro bias (rad/s, body FRD). Pure functions.

use super::gyro::GyroOut;
use super::gyro_step::GyroStepOut;
use super::isolate::GyroVerdict;
use super::{flags, Diagnosis, Element, FaultClass};

/// A gyro detection on `g.axis` (axis 0 if none): bias or drift, with its magnitude.
pub(super) fn gyro_fault(mut out: Diagnosis, g: &GyroOut) -> Diagnosis {
    let axis = g.axis.unwrap_or(0);
    out.detected = true;
    out.element = Some(Element::Gyro(axis));
    out.gyro_bias_rad_s[axis] = g.bias_rad_s;
    if g.is_drift {
        out.class = Some(FaultClass::GyroDrift);
        out.magnitude = g.drift_rad_s2;
        out.flags = flags::GYRO | flags::GYRO_DRIFT;
    } else {
        out.class = Some(FaultClass::GyroBias);
        out.magnitude = g.bias_rad_s;
        out.flags = flags::GYRO | flags::GYRO_BIAS;
    }
    out
}

/// A gyro bias held by the rate-step test on `axis` (every axis's held bias reported).
pub(super) fn step_gyro_fault(mut out: Diagnosis, axis: usize, s: &GyroStepOut) -> Diagnosis {
    let v = GyroVerdict {
        axis,
        bias_rad_s: s.bias_rad_s[axis],
        fit: 1.0,
    };
    residual_gyro_fault(&mut out, &v);
    out.detected = true;
    out.gyro_bias_rad_s = s.bias_rad_s;
    out
}

/// A gyro-bias verdict on `g.axis`: the isolator's gyro hypotheses, or the rate-step test's.
pub(super) fn residual_gyro_fault(out: &mut Diagnosis, g: &GyroVerdict) {
    out.element = Some(Element::Gyro(g.axis));
    out.class = Some(FaultClass::GyroBias);
    out.flags = flags::GYRO | flags::GYRO_BIAS;
    out.magnitude = g.bias_rad_s;
    out.gyro_bias_rad_s[g.axis] = g.bias_rad_s;
}

pub(super) fn surface_flags(class: FaultClass) -> u32 {
    flags::ACTUATOR
        | match class {
            FaultClass::Stuck => flags::STUCK,
            FaultClass::HardOver => flags::HARDOVER,
            FaultClass::Float => flags::FLOAT,
            FaultClass::LossOfEffectiveness => flags::LOSS_OF_EFFECTIVENESS,
            _ => 0,
        }
}
