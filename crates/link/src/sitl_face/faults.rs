//! Fault commands onto the simulator's fault library: MAV_CMD_INJECT_FAILURE (PX4's units and
//! failure types), MAV_CMD_FTC_INJECT_FAULT (parametric, `dialect/mavftc.xml`) and
//! MAV_CMD_FTC_CLEAR_FAULTS.
//!
//! Inputs: the command's 7 parameters (`f32`, as sent). Output: a [`FaultSpec`] injected at
//! the current simulation time (plus the onset delay, s), a COMMAND_ACK to the sender and a
//! STATUSTEXT; a refused command gets MAV_RESULT_DENIED and its reason, an unsupported PX4
//! unit or failure type MAV_RESULT_UNSUPPORTED. Codes are the generated dialect enums
//! (FAILURE_UNIT, FAILURE_TYPE, FTC_FAULT_UNIT, FTC_FAULT_KIND, FTC_FAULT_PROFILE).

use super::SitlAutopilot;
use crate::dialect::{
    FailureType as Ft, FailureUnit, FtcFaultKind as K, FtcFaultProfile as P, FtcFaultUnit as U,
    MavMessage,
};
use crate::mapping::{self, ids};
use mavftc_sitl::fault::{AdditiveFault, Fault, FaultSpec, GyroFault, SurfaceFault};
use mavftc_sitl::profile::Profile;
use mavftc_sitl::Airframe;
use num_traits::FromPrimitive;

/// PX4's "intermittent": on and off with a 1 s period, 50 % duty.
const INTERMITTENT: Profile = Profile::Intermittent {
    period_s: 1.0,
    duty: 0.5,
};

impl SitlAutopilot {
    /// MAV_CMD_INJECT_FAILURE (PX4 semantics) mapped onto the fault library:
    ///
    /// | unit | type | fault |
    /// |---|---|---|
    /// | SENSOR_GYRO (0), instance 1..3 = axis p/q/r (0 = p) | off | reads 0 (scale 0) |
    /// | | stuck | stuck |
    /// | | garbage | noise 0.5 rad/s |
    /// | | wrong | bias 0.2 rad/s |
    /// | | slow | drift 0.02 rad/s² |
    /// | | intermittent | bias 0.2 rad/s, intermittent 1 s / 50 % |
    /// | SYSTEM_SERVO (102), instance 1..n = surface (0 = first) | off | float |
    /// | | stuck | stuck where it is |
    /// | | garbage | hard-over (positive) |
    /// | | wrong | bias 0.1 rad |
    /// | | slow | loss of effectiveness η = 0.5 |
    /// | | intermittent | stuck, intermittent 1 s / 50 % |
    /// | any | ok | clears every fault |
    ///
    /// `delayed` and other units are answered MAV_RESULT_UNSUPPORTED.
    pub fn inject_failure(&mut self, params: &[f32; 7], out: &mut Vec<MavMessage>) {
        let cmd = ids::CMD_INJECT_FAILURE;
        let (unit, ty, inst) = (params[0], params[1], params[2]);
        if ![unit, ty, inst]
            .iter()
            .all(|x| x.is_finite() && *x >= 0.0 && x.fract() == 0.0)
        {
            return self.refuse(
                cmd,
                "INJECT_FAILURE params must be non-negative integers",
                out,
            );
        }
        let (unit, ty, inst) = (unit as u32, Ft::from_u32(ty as u32), inst as usize);
        if ty == Some(Ft::FAILURE_TYPE_OK) {
            return self.clear_faults(cmd, out);
        }
        let onset_s = self.t_s();
        let fault = match FailureUnit::from_u32(unit) {
            Some(FailureUnit::FAILURE_UNIT_SENSOR_GYRO) => px4_gyro(ty).map(|(fault, p)| {
                let axis = inst.saturating_sub(1);
                (Fault::Gyro { axis, fault }, p)
            }),
            Some(FailureUnit::FAILURE_UNIT_SYSTEM_SERVO) => px4_servo(ty).map(|(fault, p)| {
                let index = inst.saturating_sub(1);
                (Fault::Surface { index, fault }, p)
            }),
            _ => None,
        };
        match fault {
            Some((fault, profile)) => self.inject(
                cmd,
                FaultSpec {
                    fault,
                    onset_s,
                    profile,
                },
                out,
            ),
            None => self.ack(cmd, ids::RESULT_UNSUPPORTED, out),
        }
    }

    /// MAV_CMD_FTC_INJECT_FAULT: unit, index, kind, magnitude, profile, onset delay (s),
    /// profile parameter (0 = the default, 1).
    pub fn ftc_inject(&mut self, p: &[f32; 7], out: &mut Vec<MavMessage>) {
        let cmd = ids::CMD_FTC_INJECT_FAULT;
        if !p.iter().all(|x| x.is_finite()) {
            return self.refuse(cmd, "FTC_INJECT_FAULT: NaN/Inf parameter", out);
        }
        let (unit, index, kind, mag, prof, delay, pp) = (
            p[0] as u32,
            p[1],
            p[2] as u32,
            p[3] as f64,
            p[4] as u32,
            p[5] as f64,
            p[6] as f64,
        );
        if index < 0.0 || index.fract() != 0.0 {
            return self.refuse(
                cmd,
                "FTC_INJECT_FAULT: index must be a non-negative integer",
                out,
            );
        }
        if delay < 0.0 {
            return self.refuse(cmd, "FTC_INJECT_FAULT: onset delay in the past", out);
        }
        let Some(profile) = ftc_profile(prof, if pp > 0.0 { pp } else { 1.0 }) else {
            return self.refuse(cmd, "FTC_INJECT_FAULT: unknown profile", out);
        };
        match ftc_fault(unit, index as usize, kind, mag) {
            Ok(fault) => self.inject(
                cmd,
                FaultSpec {
                    fault,
                    onset_s: self.t_s() + delay,
                    profile,
                },
                out,
            ),
            Err(why) => self.refuse(cmd, why, out),
        }
    }

    /// Clear every injected fault (MAV_CMD_FTC_CLEAR_FAULTS, INJECT_FAILURE "ok").
    pub(super) fn clear_faults(&mut self, command: u32, out: &mut Vec<MavMessage>) {
        self.ap.sim_mut().clear_faults();
        self.ack(command, ids::RESULT_ACCEPTED, out);
        out.push(mapping::status_text(5, "SITL: all faults cleared"));
    }

    fn inject(&mut self, command: u32, spec: FaultSpec, out: &mut Vec<MavMessage>) {
        match self.ap.sim_mut().inject(spec) {
            Ok(_) => {
                self.ack(command, ids::RESULT_ACCEPTED, out);
                out.push(mapping::status_text(
                    4,
                    &format!(
                        "SITL t={:.1}s fault: {}",
                        spec.onset_s,
                        short(self.ap.airframe(), &spec)
                    ),
                ));
            }
            Err(e) => self.refuse(command, &e.to_string(), out),
        }
    }
}

/// PX4 failure type → gyro fault (see [`SitlAutopilot::inject_failure`]).
fn px4_gyro(ty: Option<Ft>) -> Option<(GyroFault, Profile)> {
    Some(match ty? {
        Ft::FAILURE_TYPE_OFF => (GyroFault::Scale { factor: 0.0 }, Profile::Step),
        Ft::FAILURE_TYPE_STUCK => (GyroFault::Stuck, Profile::Step),
        Ft::FAILURE_TYPE_GARBAGE => (GyroFault::Noise { std_rad_s: 0.5 }, Profile::Step),
        Ft::FAILURE_TYPE_WRONG => (GyroFault::Bias { bias_rad_s: 0.2 }, Profile::Step),
        Ft::FAILURE_TYPE_SLOW => (GyroFault::Drift { rate_rad_s2: 0.02 }, Profile::Step),
        Ft::FAILURE_TYPE_INTERMITTENT => (GyroFault::Bias { bias_rad_s: 0.2 }, INTERMITTENT),
        _ => return None,
    })
}

/// PX4 failure type → surface fault (see [`SitlAutopilot::inject_failure`]).
fn px4_servo(ty: Option<Ft>) -> Option<(SurfaceFault, Profile)> {
    Some(match ty? {
        Ft::FAILURE_TYPE_OFF => (SurfaceFault::Float, Profile::Step),
        Ft::FAILURE_TYPE_STUCK => (SurfaceFault::Stuck { angle_rad: None }, Profile::Step),
        Ft::FAILURE_TYPE_GARBAGE => (SurfaceFault::HardOver { positive: true }, Profile::Step),
        Ft::FAILURE_TYPE_WRONG => (SurfaceFault::Bias { bias_rad: 0.1 }, Profile::Step),
        Ft::FAILURE_TYPE_SLOW => (
            SurfaceFault::LossOfEffectiveness { eta: 0.5 },
            Profile::Step,
        ),
        Ft::FAILURE_TYPE_INTERMITTENT => (SurfaceFault::Stuck { angle_rad: None }, INTERMITTENT),
        _ => return None,
    })
}

/// FTC_FAULT_PROFILE code → profile with parameter `w` (rad/s or s, by profile).
fn ftc_profile(code: u32, w: f64) -> Option<Profile> {
    Some(match P::from_u32(code)? {
        P::FTC_FAULT_PROFILE_STEP => Profile::Step,
        P::FTC_FAULT_PROFILE_PULSE => Profile::Pulse { width_s: w },
        P::FTC_FAULT_PROFILE_OSCILLATORY => Profile::Oscillatory { omega_rad_s: w },
        P::FTC_FAULT_PROFILE_TRIANGULAR => Profile::Triangular { period_s: w },
        P::FTC_FAULT_PROFILE_SIGMOIDAL => Profile::Sigmoidal { omega_rad_s: w },
        P::FTC_FAULT_PROFILE_INCIPIENT => Profile::Incipient { omega_rad_s: w },
        P::FTC_FAULT_PROFILE_INTERMITTENT => Profile::Intermittent {
            period_s: w,
            duty: 0.5,
        },
    })
}

/// FTC_FAULT_UNIT and FTC_FAULT_KIND codes → fault of element `index` with magnitude `mag`
/// (unit by kind, see MAV_CMD_FTC_INJECT_FAULT param 4), or the refusal's reason.
fn ftc_fault(unit: u32, index: usize, kind: u32, mag: f64) -> Result<Fault, &'static str> {
    let kind = K::from_u32(kind);
    Ok(match U::from_u32(unit) {
        Some(U::FTC_FAULT_UNIT_SURFACE) => Fault::Surface {
            index,
            fault: match kind {
                Some(K::FTC_FAULT_KIND_STUCK) => SurfaceFault::Stuck {
                    angle_rad: if mag.is_nan() || mag == 0.0 {
                        None
                    } else {
                        Some(mag)
                    },
                },
                Some(K::FTC_FAULT_KIND_HARDOVER) => SurfaceFault::HardOver {
                    positive: mag >= 0.0,
                },
                Some(K::FTC_FAULT_KIND_FLOAT) => SurfaceFault::Float,
                Some(K::FTC_FAULT_KIND_LOSS_OF_EFFECTIVENESS) => {
                    SurfaceFault::LossOfEffectiveness { eta: mag }
                }
                Some(K::FTC_FAULT_KIND_BIAS) => SurfaceFault::Bias { bias_rad: mag },
                _ => return Err("FTC_INJECT_FAULT: kind not valid for a surface"),
            },
        },
        Some(U::FTC_FAULT_UNIT_GYRO) => Fault::Gyro {
            axis: index,
            fault: match kind {
                Some(K::FTC_FAULT_KIND_BIAS) => GyroFault::Bias { bias_rad_s: mag },
                Some(K::FTC_FAULT_KIND_GYRO_DRIFT) => GyroFault::Drift { rate_rad_s2: mag },
                Some(K::FTC_FAULT_KIND_GYRO_SCALE) => GyroFault::Scale { factor: mag },
                Some(K::FTC_FAULT_KIND_GYRO_STUCK) => GyroFault::Stuck,
                Some(K::FTC_FAULT_KIND_GYRO_NOISE) => GyroFault::Noise { std_rad_s: mag },
                _ => return Err("FTC_INJECT_FAULT: kind not valid for a gyro"),
            },
        },
        Some(U::FTC_FAULT_UNIT_ADDITIVE) => {
            let mut f = [0.0; 3];
            if index > 2 {
                return Err("FTC_INJECT_FAULT: additive axis must be 0..2");
            }
            f[index] = mag;
            Fault::Additive {
                fault: AdditiveFault::Constant { f_rad_s2: f },
            }
        }
        None => return Err("FTC_INJECT_FAULT: unknown unit"),
    })
}

/// Short human text (fits STATUSTEXT's 50 bytes with its prefix).
pub fn short(af: &Airframe, f: &FaultSpec) -> String {
    let name = |i: usize| af.surfaces.get(i).map(|s| s.name.as_str()).unwrap_or("?");
    match f.fault {
        Fault::Surface { index, fault } => match fault {
            SurfaceFault::Stuck { angle_rad: Some(a) } => {
                format!("{} stuck {a:.2}rad", name(index))
            }
            SurfaceFault::Stuck { angle_rad: None } => format!("{} stuck", name(index)),
            SurfaceFault::HardOver { positive } => {
                format!(
                    "{} hardover{}",
                    name(index),
                    if positive { "+" } else { "-" }
                )
            }
            SurfaceFault::Float => format!("{} float", name(index)),
            SurfaceFault::LossOfEffectiveness { eta } => format!("{} eta {eta:.2}", name(index)),
            SurfaceFault::Bias { bias_rad } => format!("{} bias {bias_rad:.2}rad", name(index)),
        },
        Fault::Gyro { axis, fault } => {
            let a = ["p", "q", "r"][axis.min(2)];
            match fault {
                GyroFault::Bias { bias_rad_s } => format!("gyro {a} bias {bias_rad_s:.3}"),
                GyroFault::Drift { rate_rad_s2 } => format!("gyro {a} drift {rate_rad_s2:.3}"),
                GyroFault::Scale { factor } => format!("gyro {a} scale {factor:.2}"),
                GyroFault::Stuck => format!("gyro {a} stuck"),
                GyroFault::Noise { std_rad_s } => format!("gyro {a} noise {std_rad_s:.3}"),
            }
        }
        Fault::Additive { .. } => "additive moment".into(),
    }
}
