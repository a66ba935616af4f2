//! Inbound MAVLink → validated domain values ([`Inbound`]).
//!
//! Input: one decoded [`MavMessage`] of our dialect. Output: an [`Inbound`] in SI units (rad,
//! rad/s, µs since boot, µs of PWM), frames body FRD and NED as in MAVLink, or a [`Reject`]
//! naming the field that was non-finite or absurd: |rate| > [`MAX_RATE_RAD_S`], |angle| > 2π,
//! PWM outside 500..=2500 µs, an attitude quaternion whose norm is off 1 by more than 0.1.
//! A message the companion and SITL do not use becomes [`Inbound::Other`] with its id.
//! HEARTBEAT carries the armed flag (`base_mode & MAV_MODE_FLAG_SAFETY_ARMED`) and
//! `system_status`; a gyro sample carries the accelerometer of the same message when it has
//! one (specific force, m/s², body FRD: HIGHRES_IMU in m/s², SCALED_IMU in mG × 9.80665e-3;
//! `None` from ATTITUDE, or when HIGHRES_IMU's `fields_updated` says the accelerometer was
//! not updated, or a value is non-finite). The flight-phase and air-data messages are decoded
//! in [`super::air`].

use crate::dialect::{self as d, MavMessage};
use mavftc_sitl::Vec3;
use mavlink_core::MessageData;

/// Largest plausible body rate (rad/s): 2000 °/s, the usual gyro full scale.
pub const MAX_RATE_RAD_S: f64 = 35.0;

/// Custom-mode marker of our SITL in its HEARTBEAT (`0x4654_0000 | mode`, "FT").
pub const SITL_MODE_MARKER: u32 = 0x4654_0000;

/// Which autopilot sent a heartbeat.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AutopilotKind {
    Px4,
    ArduPilot,
    /// Our built-in SITL (`mavftc sitl`): MAV_AUTOPILOT_GENERIC with the custom-mode marker.
    MavftcSitl,
    Other,
}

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
        /// `base_mode & MAV_MODE_FLAG_SAFETY_ARMED`.
        armed: bool,
        /// MAV_STATE value.
        system_status: u8,
    },
    Gyro {
        time_us: u64,
        rates_rad_s: Vec3,
        source: GyroSource,
        /// Specific force (m/s², body FRD) from the same message, if it has one.
        accel_m_s2: Option<Vec3>,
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
    /// PARAM_VALUE: `value` as it travelled (an integer parameter may be bit-copied into the
    /// float, see `mavftc_core::channel_map::decode_param_value`), `param_type` MAV_PARAM_TYPE.
    ParamValue {
        name: String,
        value: f32,
        param_type: u8,
        index: u16,
        count: u16,
    },
    /// VFR_HUD (no timestamp): speeds m/s, climb positive up, throttle 0..1.
    VfrHud {
        airspeed_m_s: f64,
        groundspeed_m_s: f64,
        climb_m_s: f64,
        throttle_frac: f64,
    },
    /// CURRENT_MODE's `custom_mode` (as HEARTBEAT's; the mode in force, not the intended one).
    CurrentMode {
        custom_mode: u32,
    },
    /// EXTENDED_SYS_STATE's MAV_LANDED_STATE value.
    ExtendedSysState {
        landed_state: u8,
    },
    /// EKF_STATUS_REPORT's EKF_STATUS_FLAGS bits (ArduPilot).
    EkfStatus {
        flags: u16,
    },
    /// PID_TUNING of a rate axis (0 roll, 1 pitch, 2 yaw; body FRD), rad/s (ArduPilot).
    PidTuning {
        axis: usize,
        desired_rad_s: f64,
        achieved_rad_s: f64,
    },
    /// NAV_CONTROLLER_OUTPUT's demanded roll and pitch (rad, Euler ZYX, NED).
    NavController {
        roll_rad: f64,
        pitch_rad: f64,
    },
    /// SCALED_PRESSURE: absolute pressure (Pa) and temperature (K).
    Pressure {
        time_us: u64,
        press_abs_pa: f64,
        temperature_k: f64,
    },
    /// GLOBAL_POSITION_INT's vertical speed (m/s, NED: positive down) and height above home
    /// (m).
    GlobalPosition {
        time_us: u64,
        vz_m_s: f64,
        relative_alt_m: f64,
    },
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

/// A char field as text: the bytes before the first NUL, invalid UTF-8 (e.g. a character
/// split by a sender's cut) replaced by U+FFFD rather than the whole text dropped.
fn text<const N: usize>(c: &mavlink_core::types::CharArray<N>) -> String {
    let bytes: &[u8; N] = c;
    let end = bytes.iter().position(|&b| b == 0).unwrap_or(N);
    String::from_utf8_lossy(&bytes[..end]).into_owned()
}

/// µs since boot from a `time_boot_ms` field.
fn boot_us(time_boot_ms: u32) -> u64 {
    time_boot_ms as u64 * 1000
}

/// Decode one message into a domain value.
pub fn decode(msg: &MavMessage) -> Result<Inbound, Reject> {
    Ok(match msg {
        MavMessage::HEARTBEAT(h) => heartbeat(h),
        MavMessage::HIGHRES_IMU(m) => Inbound::Gyro {
            time_us: m.time_usec,
            rates_rad_s: rates("HIGHRES_IMU.gyro", m.xgyro, m.ygyro, m.zgyro)?,
            source: GyroSource::HighresImu,
            accel_m_s2: highres_accel(m),
        },
        MavMessage::SCALED_IMU(m) => Inbound::Gyro {
            time_us: boot_us(m.time_boot_ms),
            rates_rad_s: rates(
                "SCALED_IMU.gyro",
                m.xgyro as f32 * 1e-3,
                m.ygyro as f32 * 1e-3,
                m.zgyro as f32 * 1e-3,
            )?,
            source: GyroSource::ScaledImu,
            accel_m_s2: Some(Vec3::new(m.xacc as f64, m.yacc as f64, m.zacc as f64) * MG_M_S2),
        },
        MavMessage::ATTITUDE(m) => attitude(m)?,
        MavMessage::SERVO_OUTPUT_RAW(m) => servo_output_raw(m)?,
        MavMessage::ACTUATOR_OUTPUT_STATUS(m) => actuator_output_status(m)?,
        MavMessage::ATTITUDE_TARGET(m) => Inbound::AttitudeTarget {
            time_us: boot_us(m.time_boot_ms),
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
        MavMessage::SET_ATTITUDE_TARGET(m) => set_attitude_target(m)?,
        other => parameters_and_text(other)?,
    })
}

/// The parameter protocol, STATUSTEXT, NAMED_VALUE_FLOAT, FTC_STATUS, and everything else
/// (as [`Inbound::Other`]).
fn parameters_and_text(msg: &MavMessage) -> Result<Inbound, Reject> {
    Ok(match msg {
        MavMessage::PARAM_REQUEST_LIST(_) => Inbound::ParamRequestList,
        MavMessage::PARAM_VALUE(m) => Inbound::ParamValue {
            name: text(&m.param_id),
            value: m.param_value,
            param_type: m.param_type as u8,
            index: m.param_index,
            count: m.param_count,
        },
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
        other => match super::air::decode_air(other) {
            Some(r) => r?,
            None => Inbound::Other(mavlink_core::Message::message_id(other)),
        },
    })
}

fn heartbeat(h: &d::HEARTBEAT_DATA) -> Inbound {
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
        armed: h
            .base_mode
            .contains(d::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
        system_status: h.system_status as u8,
    }
}

/// One milli-g (m/s²): SCALED_IMU's accelerometer unit.
const MG_M_S2: f64 = 9.80665e-3;

/// HIGHRES_IMU's accelerometer (m/s², FRD) when updated (bits 0-2 of `fields_updated`, or
/// no bit set at all, as some senders leave it) and finite.
fn highres_accel(m: &d::HIGHRES_IMU_DATA) -> Option<Vec3> {
    let bits = m.fields_updated.bits();
    if bits != 0 && bits & 0b111 != 0b111 {
        return None;
    }
    let a = Vec3::new(m.xacc as f64, m.yacc as f64, m.zacc as f64);
    a.iter().all(|x| x.is_finite()).then_some(a)
}

fn attitude(m: &d::ATTITUDE_DATA) -> Result<Inbound, Reject> {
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
    Ok(Inbound::Attitude {
        time_us: boot_us(m.time_boot_ms),
        euler_rad: e,
    })
}

/// Pulse widths (µs) of channels 1..=16 of a SERVO_OUTPUT_RAW.
pub fn servo_channels(m: &d::SERVO_OUTPUT_RAW_DATA) -> [u16; 16] {
    [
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
    ]
}

fn servo_output_raw(m: &d::SERVO_OUTPUT_RAW_DATA) -> Result<Inbound, Reject> {
    if m.port != 0 {
        return Ok(Inbound::Other(d::SERVO_OUTPUT_RAW_DATA::ID));
    }
    let pwm = servo_channels(m);
    if pwm.iter().any(|&p| p != 0 && !(500..=2500).contains(&p)) {
        return Err(Reject::Absurd("SERVO_OUTPUT_RAW.servoN_raw"));
    }
    Ok(Inbound::Servo {
        time_us: m.time_usec as u64,
        pwm_us: pwm,
    })
}

fn actuator_output_status(m: &d::ACTUATOR_OUTPUT_STATUS_DATA) -> Result<Inbound, Reject> {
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
    Ok(Inbound::Servo {
        time_us: m.time_usec,
        pwm_us: pwm,
    })
}

fn set_attitude_target(m: &d::SET_ATTITUDE_TARGET_DATA) -> Result<Inbound, Reject> {
    use d::AttitudeTargetTypemask as T;
    let rate_bits = T::ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
        | T::ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
        | T::ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE;
    let mask = m.type_mask.bits();
    let rates_used = mask & rate_bits.bits() == 0;
    let att_used = mask & T::ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE.bits() == 0;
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
    Ok(Inbound::SetAttitudeTarget {
        time_us: boot_us(m.time_boot_ms),
        rates_rad_s: r,
        quat: q,
        target_system: m.target_system,
    })
}

/// The rates an ATTITUDE message carries (rad/s), validated.
pub fn attitude_rates(msg: &MavMessage) -> Option<Result<(u64, Vec3), Reject>> {
    if let MavMessage::ATTITUDE(m) = msg {
        Some(
            rates("ATTITUDE.rates", m.rollspeed, m.pitchspeed, m.yawspeed)
                .map(|r| (boot_us(m.time_boot_ms), r)),
        )
    } else {
        None
    }
}
