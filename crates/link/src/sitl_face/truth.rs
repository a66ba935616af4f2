//! FTC_FAULT_TRUTH: the faults injected in the simulator whose onset has passed, as the
//! dialect's codes (FTC_FAULT_UNIT, FTC_FAULT_KIND, FTC_FAULT_PROFILE), so that clients can
//! score detectors.
//!
//! Magnitude per kind, as in MAV_CMD_FTC_INJECT_FAULT param 4: stuck angle (rad, NaN when
//! stuck where it was), hard-over sign (±1), loss of effectiveness η, bias (rad or rad/s),
//! drift (rad/s²), scale factor, noise σ (rad/s); NaN for a frozen gyro and for an additive
//! moment (index 0). Onsets and the message time are in s / µs of simulation time.

use super::SitlAutopilot;
use crate::dialect::{FtcFaultKind as K, FtcFaultProfile as P, FtcFaultUnit as U, MavMessage};
use crate::mapping::{self, TruthSlot};
use mavftc_sitl::fault::{Fault, GyroFault, SurfaceFault};
use mavftc_sitl::profile::Profile;

impl SitlAutopilot {
    pub(super) fn truth(&self) -> MavMessage {
        let t = self.t_s();
        let mut slots = Vec::with_capacity(4);
        for (f, _) in self.ap.sim().faults().iter(t) {
            if t < f.onset_s {
                continue;
            }
            let (unit, index, kind, magnitude) = codes(&f.fault);
            slots.push(TruthSlot {
                unit: unit as u8,
                index,
                kind: kind as u8,
                profile: profile_code(&f.profile) as u8,
                onset_s: f.onset_s,
                magnitude,
            });
        }
        mapping::fault_truth((t * 1e6).round() as u64, &slots)
    }
}

/// (unit, index, kind, magnitude in the kind's unit) of one fault.
fn codes(fault: &Fault) -> (U, u8, K, f64) {
    match *fault {
        Fault::Surface { index, fault } => {
            let (kind, mag) = match fault {
                SurfaceFault::Stuck { angle_rad } => {
                    (K::FTC_FAULT_KIND_STUCK, angle_rad.unwrap_or(f64::NAN))
                }
                SurfaceFault::HardOver { positive } => (
                    K::FTC_FAULT_KIND_HARDOVER,
                    if positive { 1.0 } else { -1.0 },
                ),
                SurfaceFault::Float => (K::FTC_FAULT_KIND_FLOAT, 0.0),
                SurfaceFault::LossOfEffectiveness { eta } => {
                    (K::FTC_FAULT_KIND_LOSS_OF_EFFECTIVENESS, eta)
                }
                SurfaceFault::Bias { bias_rad } => (K::FTC_FAULT_KIND_BIAS, bias_rad),
            };
            (U::FTC_FAULT_UNIT_SURFACE, index as u8, kind, mag)
        }
        Fault::Gyro { axis, fault } => {
            let (kind, mag) = match fault {
                GyroFault::Bias { bias_rad_s } => (K::FTC_FAULT_KIND_BIAS, bias_rad_s),
                GyroFault::Drift { rate_rad_s2 } => (K::FTC_FAULT_KIND_GYRO_DRIFT, rate_rad_s2),
                GyroFault::Scale { factor } => (K::FTC_FAULT_KIND_GYRO_SCALE, factor),
                GyroFault::Stuck => (K::FTC_FAULT_KIND_GYRO_STUCK, f64::NAN),
                GyroFault::Noise { std_rad_s } => (K::FTC_FAULT_KIND_GYRO_NOISE, std_rad_s),
            };
            (U::FTC_FAULT_UNIT_GYRO, axis as u8, kind, mag)
        }
        Fault::Additive { .. } => (
            U::FTC_FAULT_UNIT_ADDITIVE,
            0,
            K::FTC_FAULT_KIND_ADDITIVE,
            f64::NAN,
        ),
    }
}

fn profile_code(p: &Profile) -> P {
    match p {
        Profile::Step => P::FTC_FAULT_PROFILE_STEP,
        Profile::Pulse { .. } => P::FTC_FAULT_PROFILE_PULSE,
        Profile::Oscillatory { .. } => P::FTC_FAULT_PROFILE_OSCILLATORY,
        Profile::Triangular { .. } => P::FTC_FAULT_PROFILE_TRIANGULAR,
        Profile::Sigmoidal { .. } => P::FTC_FAULT_PROFILE_SIGMOIDAL,
        Profile::Incipient { .. } => P::FTC_FAULT_PROFILE_INCIPIENT,
        Profile::Intermittent { .. } => P::FTC_FAULT_PROFILE_INTERMITTENT,
    }
}
