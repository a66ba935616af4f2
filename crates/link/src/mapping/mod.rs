//! The one place where MAVLink messages become domain values and back.
//!
//! Inbound values are checked here: non-finite or absurd numbers (|rate| > 35 rad/s ≈
//! 2000 °/s, the usual gyro full scale; |angle| > 2π; PWM outside 500..2500 µs) are
//! rejected with a [`Reject`] reason, counted by the caller and never reach an estimator.
//! Units out of this module are SI (rad, rad/s, s, µs for PWM); frames are body FRD and
//! NED as in MAVLink. Every message id, MAV_CMD, MAV_RESULT and flag value is the one
//! generated from `dialect/*.xml` ([`ids`] names the ones other modules compare with).
//!
//! - [`inbound`]: [`decode`] and [`attitude_rates`] (MAVLink → [`Inbound`]).
//! - [`air`]: flight-phase, air-data and autopilot-reference messages (into [`Inbound`]).
//! - [`ftc`]: the FTC_* messages and the dialect's flag values for the diagnosis.
//! - [`outbound`]: heartbeats, text, setpoints and commands.
//! - [`telemetry`]: the built-in SITL's telemetry and parameters.

pub mod air;
pub mod ftc;
pub mod inbound;
pub mod outbound;
pub mod telemetry;

pub use air::*;
pub use ftc::*;
pub use inbound::*;
pub use outbound::*;
pub use telemetry::*;

/// The longest prefix of `s` of at most `max_bytes` bytes that ends on a char boundary (a
/// MAVLink char field holds bytes; a UTF-8 character is never split).
pub fn cut(s: &str, max_bytes: usize) -> &str {
    let mut end = s.len().min(max_bytes);
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    &s[..end]
}

/// MAVLink ids the companion and SITL compare with, as plain integers: message ids (the
/// generated messages' `ID`), MAV_CMD values (`u32`) and MAV_RESULT values (`u8`).
pub mod ids {
    use crate::dialect::{self as d, MavCmd, MavResult};
    use mavlink_core::MessageData;

    /// HEARTBEAT's message id (0).
    pub const HEARTBEAT: u32 = d::HEARTBEAT_DATA::ID;
    pub const HIGHRES_IMU: u32 = d::HIGHRES_IMU_DATA::ID;
    pub const SCALED_IMU: u32 = d::SCALED_IMU_DATA::ID;
    pub const ATTITUDE: u32 = d::ATTITUDE_DATA::ID;
    pub const SERVO_OUTPUT_RAW: u32 = d::SERVO_OUTPUT_RAW_DATA::ID;
    pub const ATTITUDE_TARGET: u32 = d::ATTITUDE_TARGET_DATA::ID;
    pub const SYS_STATUS: u32 = d::SYS_STATUS_DATA::ID;
    pub const FTC_FAULT_TRUTH: u32 = d::FTC_FAULT_TRUTH_DATA::ID;
    pub const VFR_HUD: u32 = d::VFR_HUD_DATA::ID;
    pub const EKF_STATUS_REPORT: u32 = d::EKF_STATUS_REPORT_DATA::ID;
    pub const CMD_SET_MESSAGE_INTERVAL: u32 = MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL as u32;
    pub const CMD_DO_SET_MODE: u32 = MavCmd::MAV_CMD_DO_SET_MODE as u32;
    pub const CMD_INJECT_FAILURE: u32 = MavCmd::MAV_CMD_INJECT_FAILURE as u32;
    pub const CMD_FTC_INJECT_FAULT: u32 = MavCmd::MAV_CMD_FTC_INJECT_FAULT as u32;
    pub const CMD_FTC_CLEAR_FAULTS: u32 = MavCmd::MAV_CMD_FTC_CLEAR_FAULTS as u32;
    pub const RESULT_ACCEPTED: u8 = MavResult::MAV_RESULT_ACCEPTED as u8;
    pub const RESULT_DENIED: u8 = MavResult::MAV_RESULT_DENIED as u8;
    pub const RESULT_UNSUPPORTED: u8 = MavResult::MAV_RESULT_UNSUPPORTED as u8;
    pub const RESULT_FAILED: u8 = MavResult::MAV_RESULT_FAILED as u8;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dialect::{self as d, MavMessage};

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
    fn text_fields_are_cut_on_char_boundaries() {
        assert_eq!(cut("abc", 10), "abc");
        assert_eq!(cut("", 0), "");
        // "é" is 2 bytes, "€" 3: a 10-byte cut never splits them.
        assert_eq!(cut("aaaaaaaaaé", 10), "aaaaaaaaa");
        assert_eq!(cut("€€€€", 10), "€€€");
        let nv = named_value(0, "déviation€€", 1.0);
        let MavMessage::NAMED_VALUE_FLOAT(m) = &nv else {
            panic!()
        };
        assert_eq!(m.name.to_str().unwrap(), "déviation");
        let pv = param_value("ééééééééé", 1.0, 0, 1);
        let MavMessage::PARAM_VALUE(m) = &pv else {
            panic!()
        };
        assert_eq!(m.param_id.to_str().unwrap(), "éééééééé");
        let st = status_text(6, &"ü".repeat(40));
        let MavMessage::STATUSTEXT(m) = &st else {
            panic!()
        };
        assert_eq!(m.text.to_str().unwrap(), "ü".repeat(25));
    }

    #[test]
    fn inbound_text_with_a_split_character_keeps_its_valid_part() {
        // 9 bytes of ASCII and the first byte of "é": invalid UTF-8 at the end.
        let mut name = [0u8; 10];
        name[..9].copy_from_slice(b"aaaaaaaaa");
        name[9] = 0xC3;
        let m = d::NAMED_VALUE_FLOAT_DATA {
            time_boot_ms: 0,
            value: 2.0,
            name: name.into(),
        };
        match decode(&MavMessage::NAMED_VALUE_FLOAT(m)) {
            Ok(Inbound::NamedValueFloat { name, value }) => {
                assert_eq!(name, "aaaaaaaaa\u{FFFD}");
                assert_eq!(value, 2.0);
            }
            other => panic!("{other:?}"),
        }
        let mut text = [0xFFu8; 50];
        text[0] = b'A';
        let m = d::STATUSTEXT_DATA {
            text: text.into(),
            ..Default::default()
        };
        assert!(matches!(
            decode(&MavMessage::STATUSTEXT(m)),
            Ok(Inbound::StatusText { text, .. }) if text.starts_with('A')
        ));
    }

    #[test]
    fn flag_values_agree_with_the_dialect() {
        // The core's domain flags (it cannot name the dialect) must be the wire's bits, every one.
        use d::FtcFaultFlags as F;
        use mavftc_core::diagnose::flags as f;
        let pairs = [
            (F::FTC_FAULT_FLAGS_ACTUATOR, f::ACTUATOR),
            (F::FTC_FAULT_FLAGS_GYRO, f::GYRO),
            (F::FTC_FAULT_FLAGS_STUCK, f::STUCK),
            (F::FTC_FAULT_FLAGS_HARDOVER, f::HARDOVER),
            (F::FTC_FAULT_FLAGS_FLOAT, f::FLOAT),
            (
                F::FTC_FAULT_FLAGS_LOSS_OF_EFFECTIVENESS,
                f::LOSS_OF_EFFECTIVENESS,
            ),
            (F::FTC_FAULT_FLAGS_GYRO_BIAS, f::GYRO_BIAS),
            (F::FTC_FAULT_FLAGS_GYRO_DRIFT, f::GYRO_DRIFT),
            (F::FTC_FAULT_FLAGS_GYRO_STUCK, f::GYRO_STUCK),
            (F::FTC_FAULT_FLAGS_GYRO_NOISE, f::GYRO_NOISE),
            (F::FTC_FAULT_FLAGS_ADDITIVE, f::ADDITIVE),
            (F::FTC_FAULT_FLAGS_TELEMETRY_LOSS, f::TELEMETRY_LOSS),
            (F::FTC_FAULT_FLAGS_AUTHORITY_EXCEEDED, f::AUTHORITY_EXCEEDED),
        ];
        let mut all = 0;
        for (wire, domain) in pairs {
            assert_eq!(wire.bits(), domain, "{wire:?}");
            all |= domain;
        }
        assert_eq!(F::all().bits(), all, "a dialect flag without a domain flag");
    }

    #[test]
    fn ids_are_the_published_numbers() {
        // The wire values are published (dialect/mavftc.xml, common.xml): they never change.
        assert_eq!(
            [
                ids::HEARTBEAT,
                ids::HIGHRES_IMU,
                ids::SCALED_IMU,
                ids::ATTITUDE,
                ids::SERVO_OUTPUT_RAW,
                ids::ATTITUDE_TARGET,
                ids::SYS_STATUS,
                ids::FTC_FAULT_TRUTH,
            ],
            [0, 105, 26, 30, 36, 83, 1, 43004]
        );
        assert_eq!(
            [
                ids::CMD_SET_MESSAGE_INTERVAL,
                ids::CMD_DO_SET_MODE,
                ids::CMD_INJECT_FAILURE,
                ids::CMD_FTC_INJECT_FAULT,
                ids::CMD_FTC_CLEAR_FAULTS,
            ],
            [511, 176, 420, 44000, 44001]
        );
        assert_eq!(
            [
                ids::RESULT_ACCEPTED,
                ids::RESULT_DENIED,
                ids::RESULT_UNSUPPORTED,
                ids::RESULT_FAILED,
            ],
            [0, 2, 3, 4]
        );
    }

    #[test]
    fn diagnosis_codes_are_the_dialect_values() {
        use mavftc_core::diagnose::FaultClass;
        assert_eq!(
            [
                OutputModeCode::Monitor,
                OutputModeCode::Rates,
                OutputModeCode::Attitude,
                OutputModeCode::Inhibited,
            ]
            .map(output_mode),
            [0, 1, 2, 3]
        );
        assert_eq!(blamed_surface_health(Some(FaultClass::Stuck)), 32 | 1 | 2);
        assert_eq!(
            blamed_surface_health(Some(FaultClass::HardOver)),
            32 | 1 | 4
        );
        assert_eq!(blamed_surface_health(Some(FaultClass::Float)), 32 | 1 | 8);
        assert_eq!(
            blamed_surface_health(Some(FaultClass::LossOfEffectiveness)),
            32 | 1 | 16
        );
        assert_eq!(blamed_surface_health(None), 32 | 1);
        assert_eq!(sensor_flags(None, false), 0);
        assert_eq!(sensor_flags(Some(2), true), 4 | 32);
        assert_eq!(sensor_flags(Some(0), false), 1);
    }
}
