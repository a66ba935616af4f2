//! The one place where MAVLink messages become domain values and back.
//!
//! Inbound values are checked here: non-finite or absurd numbers (|rate| > 35 rad/s ≈
//! 2000 °/s, the usual gyro full scale; |angle| > 2π; PWM outside 500..2500 µs) are
//! rejected with a [`Reject`] reason, counted by the caller and never reach an estimator.
//! Units out of this module are SI (rad, rad/s, s, µs for PWM); frames are body FRD and
//! NED as in MAVLink.

use super::dialect::{self as d, MavMessage};
use mavftc_sitl::Vec3;
use num_traits::FromPrimitive;

/// Largest plausible body rate (rad/s).
pub const MAX_RATE_RAD_S: f64 = 35.0;

/// Which autopilot sent a heartbeat.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AutopilotKind {
    Px4,
    ArduPilot,
    /// Our built-in SITL (`mavftc sitl`): MAV_AUTOPILOT_GENERIC with the custom-mode marker.
    MavftcSitl,
    Other,
}

/// Custom-mode marker of our SITL in its HEARTBEAT (`0x4654_0000 | mode`, "FT").
pub const SITL_MODE_MARKER: u32 = 0x4654_0000;

/// Where a gyro sample came from (lower is better).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum GyroSource {
    HighresImu = 0,
    ScaledImu = 1,
    Attitude = 2,
}

/// A decoded, validated inbound message.
#[derive(Debug, Clone, PartialEq)]
pub enum Inbound {
    Heartbeat {
        autopilot: AutopilotKind,
        is_vehicle: bool,
        custom_mode: u32,
    },
    Gyro {
        time_us: u64,
        rates_rad_s: Vec3,
        source: GyroSource,
    },
    Attitude {
        time_us: u64,
        euler_rad: Vec3,
    },
    /// Output pulse widths (µs) of channels 1..=16 (0 = not reported).
    Servo {
        time_us: u64,
        pwm_us: [u16; 16],
    },
    AttitudeTarget {
        time_us: u64,
        rates_rad_s: Vec3,
    },
    CommandAck {
        command: u32,
        result: u8,
        target_system: u8,
        target_component: u8,
    },
    Command {
        command: u32,
        params: [f32; 7],
        target_system: u8,
        target_component: u8,
    },
    SetAttitudeTarget {
        time_us: u64,
        rates_rad_s: Option<Vec3>,
        quat: Option<[f32; 4]>,
        target_system: u8,
    },
    ParamRequestList,
    ParamRequestRead {
        id: String,
        index: i16,
    },
    ParamSet {
        id: String,
        value: f32,
    },
    StatusText {
        severity: u8,
        text: String,
    },
    NamedValueFloat {
        name: String,
        value: f32,
    },
    FtcStatus {
        state: u8,
        flags: u32,
    },
    Other(u32),
}

/// Why an inbound message was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Reject {
    #[error("non-finite value in {0}")]
    NonFinite(&'static str),
    #[error("absurd value in {0}")]
    Absurd(&'static str),
}

fn rates(name: &'static str, p: f32, q: f32, r: f32) -> Result<Vec3, Reject> {
    let v = Vec3::new(p as f64, q as f64, r as f64);
    if !v.iter().all(|x| x.is_finite()) {
        return Err(Reject::NonFinite(name));
    }
    if v.iter().any(|x| x.abs() > MAX_RATE_RAD_S) {
        return Err(Reject::Absurd(name));
    }
    Ok(v)
}

fn text<const N: usize>(c: &mavlink_core::types::CharArray<N>) -> String {
    c.to_str().unwrap_or("").trim_end_matches('\0').to_string()
}

/// Decode one message into a domain value.
pub fn decode(msg: &MavMessage) -> Result<Inbound, Reject> {
    Ok(match msg {
        MavMessage::HEARTBEAT(h) => {
            let autopilot = match h.autopilot {
                d::MavAutopilot::MAV_AUTOPILOT_PX4 => AutopilotKind::Px4,
                d::MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA => AutopilotKind::ArduPilot,
                d::MavAutopilot::MAV_AUTOPILOT_GENERIC
                    if h.custom_mode & 0xFFFF_0000 == SITL_MODE_MARKER =>
                {
                    AutopilotKind::MavftcSitl
                }
                _ => AutopilotKind::Other,
            };
            let is_vehicle = !matches!(
                h.mavtype,
                d::MavType::MAV_TYPE_GCS
                    | d::MavType::MAV_TYPE_ONBOARD_CONTROLLER
                    | d::MavType::MAV_TYPE_GIMBAL
                    | d::MavType::MAV_TYPE_CAMERA
            ) && h.autopilot != d::MavAutopilot::MAV_AUTOPILOT_INVALID;
            Inbound::Heartbeat {
                autopilot,
                is_vehicle,
                custom_mode: h.custom_mode,
            }
        }
        MavMessage::HIGHRES_IMU(m) => Inbound::Gyro {
            time_us: m.time_usec,
            rates_rad_s: rates("HIGHRES_IMU.gyro", m.xgyro, m.ygyro, m.zgyro)?,
            source: GyroSource::HighresImu,
        },
        MavMessage::SCALED_IMU(m) => Inbound::Gyro {
            time_us: m.time_boot_ms as u64 * 1000,
            rates_rad_s: rates(
                "SCALED_IMU.gyro",
                m.xgyro as f32 * 1e-3,
                m.ygyro as f32 * 1e-3,
                m.zgyro as f32 * 1e-3,
            )?,
            source: GyroSource::ScaledImu,
        },
        MavMessage::ATTITUDE(m) => {
            let e = Vec3::new(m.roll as f64, m.pitch as f64, m.yaw as f64);
            if !e.iter().all(|x| x.is_finite()) {
                return Err(Reject::NonFinite("ATTITUDE.angles"));
            }
            if e.iter().any(|x| x.abs() > 2.0 * std::f64::consts::PI) {
                return Err(Reject::Absurd("ATTITUDE.angles"));
            }
            // The message is refused whole if its rates are bad; `attitude_rates` hands the
            // (validated) rates to the caller as a lower-grade gyro sample.
            rates("ATTITUDE.rates", m.rollspeed, m.pitchspeed, m.yawspeed)?;
            Inbound::Attitude {
                time_us: m.time_boot_ms as u64 * 1000,
                euler_rad: e,
            }
        }
        MavMessage::SERVO_OUTPUT_RAW(m) => {
            if m.port != 0 {
                return Ok(Inbound::Other(36));
            }
            let pwm = [
                m.servo1_raw,
                m.servo2_raw,
                m.servo3_raw,
                m.servo4_raw,
                m.servo5_raw,
                m.servo6_raw,
                m.servo7_raw,
                m.servo8_raw,
                m.servo9_raw,
                m.servo10_raw,
                m.servo11_raw,
                m.servo12_raw,
                m.servo13_raw,
                m.servo14_raw,
                m.servo15_raw,
                m.servo16_raw,
            ];
            if pwm.iter().any(|&p| p != 0 && !(500..=2500).contains(&p)) {
                return Err(Reject::Absurd("SERVO_OUTPUT_RAW.servoN_raw"));
            }
            Inbound::Servo {
                time_us: m.time_usec as u64,
                pwm_us: pwm,
            }
        }
        MavMessage::ACTUATOR_OUTPUT_STATUS(m) => {
            let mut pwm = [0u16; 16];
            for (i, v) in m.actuator.iter().take(16).enumerate() {
                if i < m.active as usize {
                    if !v.is_finite() {
                        return Err(Reject::NonFinite("ACTUATOR_OUTPUT_STATUS.actuator"));
                    }
                    if !(500.0..=2500.0).contains(v) {
                        return Err(Reject::Absurd("ACTUATOR_OUTPUT_STATUS.actuator"));
                    }
                    pwm[i] = v.round() as u16;
                }
            }
            Inbound::Servo {
                time_us: m.time_usec,
                pwm_us: pwm,
            }
        }
        MavMessage::ATTITUDE_TARGET(m) => Inbound::AttitudeTarget {
            time_us: m.time_boot_ms as u64 * 1000,
            rates_rad_s: rates(
                "ATTITUDE_TARGET.rates",
                m.body_roll_rate,
                m.body_pitch_rate,
                m.body_yaw_rate,
            )?,
        },
        MavMessage::COMMAND_ACK(m) => Inbound::CommandAck {
            command: m.command as u32,
            result: m.result as u8,
            target_system: m.target_system,
            target_component: m.target_component,
        },
        MavMessage::COMMAND_LONG(m) => Inbound::Command {
            command: m.command as u32,
            params: [
                m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7,
            ],
            target_system: m.target_system,
            target_component: m.target_component,
        },
        MavMessage::SET_ATTITUDE_TARGET(m) => {
            let mask = m.type_mask.bits();
            let rates_used = mask & 0b111 == 0;
            let att_used = mask & 0x80 == 0;
            let r = if rates_used {
                Some(rates(
                    "SET_ATTITUDE_TARGET.rates",
                    m.body_roll_rate,
                    m.body_pitch_rate,
                    m.body_yaw_rate,
                )?)
            } else {
                None
            };
            let q = if att_used {
                if !m.q.iter().all(|x| x.is_finite()) {
                    return Err(Reject::NonFinite("SET_ATTITUDE_TARGET.q"));
                }
                let n: f32 = m.q.iter().map(|x| x * x).sum::<f32>().sqrt();
                if (n - 1.0).abs() > 0.1 {
                    return Err(Reject::Absurd("SET_ATTITUDE_TARGET.q"));
                }
                Some(m.q)
            } else {
                None
            };
            Inbound::SetAttitudeTarget {
                time_us: m.time_boot_ms as u64 * 1000,
                rates_rad_s: r,
                quat: q,
                target_system: m.target_system,
            }
        }
        MavMessage::PARAM_REQUEST_LIST(_) => Inbound::ParamRequestList,
        MavMessage::PARAM_REQUEST_READ(m) => Inbound::ParamRequestRead {
            id: text(&m.param_id),
            index: m.param_index,
        },
        MavMessage::PARAM_SET(m) => {
            if !m.param_value.is_finite() {
                return Err(Reject::NonFinite("PARAM_SET.param_value"));
            }
            Inbound::ParamSet {
                id: text(&m.param_id),
                value: m.param_value,
            }
        }
        MavMessage::STATUSTEXT(m) => Inbound::StatusText {
            severity: m.severity as u8,
            text: text(&m.text),
        },
        MavMessage::NAMED_VALUE_FLOAT(m) => Inbound::NamedValueFloat {
            name: text(&m.name),
            value: m.value,
        },
        MavMessage::FTC_STATUS(m) => Inbound::FtcStatus {
            state: m.state as u8,
            flags: m.fault_flags.bits(),
        },
        other => Inbound::Other(mavlink_core::Message::message_id(other)),
    })
}

/// The rates an ATTITUDE message carries (rad/s), validated.
pub fn attitude_rates(msg: &MavMessage) -> Option<Result<(u64, Vec3), Reject>> {
    if let MavMessage::ATTITUDE(m) = msg {
        Some(
            rates("ATTITUDE.rates", m.rollspeed, m.pitchspeed, m.yawspeed)
                .map(|r| (m.time_boot_ms as u64 * 1000, r)),
        )
    } else {
        None
    }
}

fn f3(v: &Vec3) -> [f32; 3] {
    [v[0] as f32, v[1] as f32, v[2] as f32]
}

/// Domain values of the FTC_* messages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FtcStatus {
    pub time_us: u64,
    pub fault_estimate_rad_s2: Vec3,
    pub residual_rad_s: Vec3,
    pub residual_norm: f64,
    pub residual_threshold: f64,
    pub fault_flags: u32,
    pub state: u8,
    pub output_mode: u8,
    pub blamed_element: i8,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorHealth {
    pub time_us: u64,
    pub effectiveness: [f64; 8],
    pub stuck_rad: [f64; 8],
    pub health_flags: [u8; 8],
    pub surface_count: u8,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorHealth {
    pub time_us: u64,
    pub gyro_bias_rad_s: Vec3,
    pub corrected_rates_rad_s: Vec3,
    pub flags: u16,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FtcControl {
    pub time_us: u64,
    pub reference_rates_rad_s: Vec3,
    pub setpoint_rates_rad_s: Vec3,
    pub fault_compensation_rad_s2: Vec3,
    pub robust_term_rad_s2: Vec3,
}

/// One injected fault as reported by the SITL's ground truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthSlot {
    pub unit: u8,
    pub index: u8,
    pub kind: u8,
    pub profile: u8,
    pub onset_s: f64,
    pub magnitude: f64,
}

pub fn ftc_status(s: &FtcStatus) -> MavMessage {
    MavMessage::FTC_STATUS(d::FTC_STATUS_DATA {
        time_usec: s.time_us,
        fault_estimate: f3(&s.fault_estimate_rad_s2),
        residual: f3(&s.residual_rad_s),
        residual_norm: s.residual_norm as f32,
        residual_threshold: s.residual_threshold as f32,
        fault_flags: d::FtcFaultFlags::from_bits_truncate(s.fault_flags),
        state: d::FtcSupervisorState::from_u8(s.state)
            .unwrap_or(d::FtcSupervisorState::FTC_SUPERVISOR_STATE_NOMINAL),
        output_mode: d::FtcOutputMode::from_u8(s.output_mode)
            .unwrap_or(d::FtcOutputMode::FTC_OUTPUT_MODE_MONITOR),
        blamed_element: s.blamed_element,
    })
}

pub fn actuator_health(a: &ActuatorHealth) -> MavMessage {
    MavMessage::FTC_ACTUATOR_HEALTH(d::FTC_ACTUATOR_HEALTH_DATA {
        time_usec: a.time_us,
        effectiveness: a.effectiveness.map(|x| x as f32),
        stuck_position: a.stuck_rad.map(|x| x as f32),
        health_flags: a.health_flags,
        surface_count: a.surface_count,
    })
}

pub fn sensor_health(s: &SensorHealth) -> MavMessage {
    MavMessage::FTC_SENSOR_HEALTH(d::FTC_SENSOR_HEALTH_DATA {
        time_usec: s.time_us,
        gyro_bias: f3(&s.gyro_bias_rad_s),
        corrected_rates: f3(&s.corrected_rates_rad_s),
        flags: d::FtcSensorFlags::from_bits_truncate(s.flags),
    })
}

pub fn ftc_control(c: &FtcControl) -> MavMessage {
    MavMessage::FTC_CONTROL(d::FTC_CONTROL_DATA {
        time_usec: c.time_us,
        reference_rates: f3(&c.reference_rates_rad_s),
        setpoint_rates: f3(&c.setpoint_rates_rad_s),
        fault_compensation: f3(&c.fault_compensation_rad_s2),
        robust_term: f3(&c.robust_term_rad_s2),
    })
}

pub fn fault_truth(time_us: u64, slots: &[TruthSlot]) -> MavMessage {
    let mut m = d::FTC_FAULT_TRUTH_DATA {
        time_usec: time_us,
        fault_count: slots.len().min(4) as u8,
        ..Default::default()
    };
    for (i, s) in slots.iter().take(4).enumerate() {
        m.unit[i] = s.unit;
        m.index[i] = s.index;
        m.kind[i] = s.kind;
        m.profile[i] = s.profile;
        m.onset_s[i] = s.onset_s as f32;
        m.magnitude[i] = s.magnitude as f32;
    }
    MavMessage::FTC_FAULT_TRUTH(m)
}

/// HEARTBEAT of the companion (onboard controller, no autopilot).
pub fn companion_heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(d::HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: d::MavType::MAV_TYPE_ONBOARD_CONTROLLER,
        autopilot: d::MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: d::MavModeFlag::empty(),
        system_status: d::MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

/// HEARTBEAT of the SITL autopilot (fixed wing) with its mode in the custom mode.
pub fn sitl_heartbeat(mode: u32, armed: bool) -> MavMessage {
    let mut base = d::MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
    if armed {
        base |= d::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
    }
    MavMessage::HEARTBEAT(d::HEARTBEAT_DATA {
        custom_mode: SITL_MODE_MARKER | (mode & 0xFFFF),
        mavtype: d::MavType::MAV_TYPE_FIXED_WING,
        autopilot: d::MavAutopilot::MAV_AUTOPILOT_GENERIC,
        base_mode: base,
        system_status: d::MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

/// STATUSTEXT (text cut to 50 bytes on a char boundary).
pub fn status_text(severity: u8, msg: &str) -> MavMessage {
    let mut end = msg.len().min(50);
    while !msg.is_char_boundary(end) {
        end -= 1;
    }
    MavMessage::STATUSTEXT(d::STATUSTEXT_DATA {
        severity: d::MavSeverity::from_u8(severity).unwrap_or(d::MavSeverity::MAV_SEVERITY_INFO),
        text: msg[..end].into(),
        id: 0,
        chunk_seq: 0,
    })
}

/// NAMED_VALUE_FLOAT (name at most 10 characters).
pub fn named_value(time_boot_ms: u32, name: &str, value: f64) -> MavMessage {
    MavMessage::NAMED_VALUE_FLOAT(d::NAMED_VALUE_FLOAT_DATA {
        time_boot_ms,
        value: value as f32,
        name: name[..name.len().min(10)].into(),
    })
}

/// SET_ATTITUDE_TARGET with body rates only (attitude and thrust ignored), explicit mask.
pub fn set_rates(time_boot_ms: u32, target: (u8, u8), rates_rad_s: &Vec3) -> MavMessage {
    let mask = d::AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE
        | d::AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE;
    MavMessage::SET_ATTITUDE_TARGET(d::SET_ATTITUDE_TARGET_DATA {
        time_boot_ms,
        q: [1.0, 0.0, 0.0, 0.0],
        body_roll_rate: rates_rad_s[0] as f32,
        body_pitch_rate: rates_rad_s[1] as f32,
        body_yaw_rate: rates_rad_s[2] as f32,
        thrust: 0.0,
        target_system: target.0,
        target_component: target.1,
        type_mask: mask,
        thrust_body: [0.0; 3],
    })
}

/// SET_ATTITUDE_TARGET with the attitude quaternion only (body rates and thrust ignored),
/// for ArduPlane GUIDED which ignores body rates.
pub fn set_attitude(time_boot_ms: u32, target: (u8, u8), q_wxyz: [f32; 4]) -> MavMessage {
    let mask = d::AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
        | d::AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
        | d::AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
        | d::AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE;
    MavMessage::SET_ATTITUDE_TARGET(d::SET_ATTITUDE_TARGET_DATA {
        time_boot_ms,
        q: q_wxyz,
        target_system: target.0,
        target_component: target.1,
        type_mask: mask,
        ..Default::default()
    })
}

/// COMMAND_LONG.
pub fn command_long(target: (u8, u8), command: u32, params: [f32; 7]) -> Option<MavMessage> {
    Some(MavMessage::COMMAND_LONG(d::COMMAND_LONG_DATA {
        param1: params[0],
        param2: params[1],
        param3: params[2],
        param4: params[3],
        param5: params[4],
        param6: params[5],
        param7: params[6],
        command: d::MavCmd::from_u32(command)?,
        target_system: target.0,
        target_component: target.1,
        confirmation: 0,
    }))
}

/// MAV_CMD_SET_MESSAGE_INTERVAL for message `id` at `rate_hz`.
pub fn set_message_interval(target: (u8, u8), id: u32, rate_hz: f64) -> Option<MavMessage> {
    command_long(
        target,
        d::MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL as u32,
        [id as f32, (1e6 / rate_hz) as f32, 0.0, 0.0, 0.0, 0.0, 0.0],
    )
}

/// COMMAND_ACK.
pub fn command_ack(command: u32, result: u8, target: (u8, u8)) -> Option<MavMessage> {
    Some(MavMessage::COMMAND_ACK(d::COMMAND_ACK_DATA {
        command: d::MavCmd::from_u32(command)?,
        result: d::MavResult::from_u8(result).unwrap_or(d::MavResult::MAV_RESULT_FAILED),
        progress: 0,
        result_param2: 0,
        target_system: target.0,
        target_component: target.1,
    }))
}

/// MAVLink ids the companion and SITL use.
pub mod ids {
    pub const HIGHRES_IMU: u32 = 105;
    pub const SCALED_IMU: u32 = 26;
    pub const ATTITUDE: u32 = 30;
    pub const SERVO_OUTPUT_RAW: u32 = 36;
    pub const ATTITUDE_TARGET: u32 = 83;
    pub const SYS_STATUS: u32 = 1;
    pub const CMD_SET_MESSAGE_INTERVAL: u32 = 511;
    pub const CMD_DO_SET_MODE: u32 = 176;
    pub const CMD_INJECT_FAILURE: u32 = 420;
    pub const CMD_FTC_INJECT_FAULT: u32 = 44000;
    pub const CMD_FTC_CLEAR_FAULTS: u32 = 44001;
    pub const RESULT_ACCEPTED: u8 = 0;
    pub const RESULT_DENIED: u8 = 2;
    pub const RESULT_UNSUPPORTED: u8 = 3;
    pub const RESULT_FAILED: u8 = 4;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nan_and_absurd_rates_are_rejected() {
        let mut m = d::HIGHRES_IMU_DATA::default();
        m.xgyro = f32::NAN;
        assert_eq!(
            decode(&MavMessage::HIGHRES_IMU(m.clone())),
            Err(Reject::NonFinite("HIGHRES_IMU.gyro"))
        );
        m.xgyro = 1e6;
        assert_eq!(
            decode(&MavMessage::HIGHRES_IMU(m)),
            Err(Reject::Absurd("HIGHRES_IMU.gyro"))
        );
        let s = d::SERVO_OUTPUT_RAW_DATA {
            servo1_raw: 9000,
            ..Default::default()
        };
        assert!(decode(&MavMessage::SERVO_OUTPUT_RAW(s)).is_err());
    }

    #[test]
    fn flag_values_agree_with_the_dialect() {
        use mavftc_core::diagnose::flags as f;
        assert_eq!(
            d::FtcFaultFlags::FTC_FAULT_FLAGS_ACTUATOR.bits(),
            f::ACTUATOR
        );
        assert_eq!(d::FtcFaultFlags::FTC_FAULT_FLAGS_STUCK.bits(), f::STUCK);
        assert_eq!(
            d::FtcFaultFlags::FTC_FAULT_FLAGS_GYRO_BIAS.bits(),
            f::GYRO_BIAS
        );
        assert_eq!(
            d::FtcFaultFlags::FTC_FAULT_FLAGS_ADDITIVE.bits(),
            f::ADDITIVE
        );
        assert_eq!(
            d::FtcFaultFlags::FTC_FAULT_FLAGS_TELEMETRY_LOSS.bits(),
            f::TELEMETRY_LOSS
        );
        assert_eq!(
            d::FtcFaultFlags::FTC_FAULT_FLAGS_AUTHORITY_EXCEEDED.bits(),
            f::AUTHORITY_EXCEEDED
        );
        assert_eq!(d::FtcFaultFlags::all().bits(), 8191);
    }
}

// ---- SITL telemetry (the built-in autopilot's face) ----

/// ATTITUDE (angles rad NED/FRD Euler ZYX, rates rad/s).
pub fn attitude(time_boot_ms: u32, euler_rad: &Vec3, rates_rad_s: &Vec3) -> MavMessage {
    MavMessage::ATTITUDE(d::ATTITUDE_DATA {
        time_boot_ms,
        roll: euler_rad[0] as f32,
        pitch: euler_rad[1] as f32,
        yaw: euler_rad[2] as f32,
        rollspeed: rates_rad_s[0] as f32,
        pitchspeed: rates_rad_s[1] as f32,
        yawspeed: rates_rad_s[2] as f32,
    })
}

/// HIGHRES_IMU with the gyro (rad/s) and a level-flight accelerometer (m/s², FRD).
pub fn highres_imu(time_us: u64, gyro_rad_s: &Vec3) -> MavMessage {
    MavMessage::HIGHRES_IMU(d::HIGHRES_IMU_DATA {
        time_usec: time_us,
        zacc: -9.80665,
        xgyro: gyro_rad_s[0] as f32,
        ygyro: gyro_rad_s[1] as f32,
        zgyro: gyro_rad_s[2] as f32,
        fields_updated: d::HighresImuUpdatedFlags::from_bits_truncate(0b11_1111),
        ..Default::default()
    })
}

/// SERVO_OUTPUT_RAW port 0 from pulse widths (µs) of channels 1..=16.
pub fn servo_output_raw(time_us: u64, pwm: &[u16; 16]) -> MavMessage {
    MavMessage::SERVO_OUTPUT_RAW(d::SERVO_OUTPUT_RAW_DATA {
        time_usec: time_us as u32,
        servo1_raw: pwm[0],
        servo2_raw: pwm[1],
        servo3_raw: pwm[2],
        servo4_raw: pwm[3],
        servo5_raw: pwm[4],
        servo6_raw: pwm[5],
        servo7_raw: pwm[6],
        servo8_raw: pwm[7],
        port: 0,
        servo9_raw: pwm[8],
        servo10_raw: pwm[9],
        servo11_raw: pwm[10],
        servo12_raw: pwm[11],
        servo13_raw: pwm[12],
        servo14_raw: pwm[13],
        servo15_raw: pwm[14],
        servo16_raw: pwm[15],
    })
}

/// ATTITUDE_TARGET (the rate setpoint the inner loop tracks, rad/s; attitude target q).
pub fn attitude_target(time_boot_ms: u32, q_wxyz: [f32; 4], rates_rad_s: &Vec3) -> MavMessage {
    MavMessage::ATTITUDE_TARGET(d::ATTITUDE_TARGET_DATA {
        time_boot_ms,
        q: q_wxyz,
        body_roll_rate: rates_rad_s[0] as f32,
        body_pitch_rate: rates_rad_s[1] as f32,
        body_yaw_rate: rates_rad_s[2] as f32,
        thrust: 0.5,
        type_mask: d::AttitudeTargetTypemask::empty(),
    })
}

/// SYS_STATUS with the gyro's health bit.
pub fn sys_status(gyro_healthy: bool, load_permille: u16) -> MavMessage {
    let gyro = d::MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_GYRO;
    MavMessage::SYS_STATUS(d::SYS_STATUS_DATA {
        onboard_control_sensors_present: gyro,
        onboard_control_sensors_enabled: gyro,
        onboard_control_sensors_health: if gyro_healthy {
            gyro
        } else {
            d::MavSysStatusSensor::empty()
        },
        load: load_permille,
        voltage_battery: u16::MAX,
        current_battery: -1,
        battery_remaining: -1,
        ..Default::default()
    })
}

/// PARAM_VALUE (REAL32).
pub fn param_value(id: &str, value: f32, index: u16, count: u16) -> MavMessage {
    MavMessage::PARAM_VALUE(d::PARAM_VALUE_DATA {
        param_value: value,
        param_count: count,
        param_index: index,
        param_id: id[..id.len().min(16)].into(),
        param_type: d::MavParamType::MAV_PARAM_TYPE_REAL32,
    })
}
