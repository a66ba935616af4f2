//! Inbound flight-phase, air-data and autopilot-reference messages → [`Inbound`] in SI units.
//!
//! Input: one decoded [`MavMessage`]. Output: `Some(Ok(..))` for the messages below, `Some(Err)`
//! naming the refused field, `None` for any other message. Conversions (all here, nowhere
//! else):
//! - VFR_HUD: airspeed, groundspeed, climb (m/s; climb positive up, as sent), throttle
//!   % → fraction 0..1. The message has no timestamp.
//! - EXTENDED_SYS_STATE: `landed_state` (MAV_LANDED_STATE value).
//! - EKF_STATUS_REPORT (ArduPilot dialect): `flags` (EKF_STATUS_FLAGS bits).
//! - PID_TUNING (ArduPilot dialect): axis 1/2/3 (roll/pitch/yaw) → body FRD axis 0/1/2;
//!   `desired` / `achieved` deg/s → rad/s (ArduPlane fills them in deg/s; the XML has no
//!   units). Other axes (ACCZ, steering, ...) are [`Inbound::Other`].
//! - NAV_CONTROLLER_OUTPUT: `nav_roll` / `nav_pitch` deg → rad (demanded attitude, NED).
//! - SCALED_PRESSURE: `press_abs` hPa → Pa, `temperature` cdegC → K, `time_boot_ms` → µs.
//! - GLOBAL_POSITION_INT: `vz` cm/s → m/s (NED, positive down), `relative_alt` mm → m (above
//!   home), `time_boot_ms` → µs.
//! - CURRENT_MODE: `custom_mode` (the same value as HEARTBEAT's `custom_mode`; PX4 sends it
//!   when its vehicle status changes, so a mode change arrives within tens of ms instead of at
//!   the next 1 Hz HEARTBEAT).
//!
//! Outbound, for the built-in SITL: [`vfr_hud`] and [`ekf_status_report`] (the reverse
//! conversions).
//!
//! Refused: non-finite values; |airspeed|, |groundspeed| > [`MAX_SPEED_M_S`]; |climb| >
//! [`MAX_SPEED_M_S`]; |PID rate| > [`super::MAX_RATE_RAD_S`]; |nav angle| > π; pressure outside
//! (0, 2000] hPa; temperature below 100 K.

use super::inbound::{Inbound, Reject, MAX_RATE_RAD_S};
use crate::dialect::{self as d, MavMessage};
use mavlink_core::MessageData;

/// Largest plausible air or ground speed (m/s).
pub const MAX_SPEED_M_S: f64 = 300.0;

fn finite(name: &'static str, v: f64) -> Result<f64, Reject> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(Reject::NonFinite(name))
    }
}

fn bounded(name: &'static str, v: f32, max: f64) -> Result<f64, Reject> {
    let v = finite(name, v as f64)?;
    if v.abs() > max {
        return Err(Reject::Absurd(name));
    }
    Ok(v)
}

/// Decode one of the messages named in the module doc; `None` for any other.
pub fn decode_air(msg: &MavMessage) -> Option<Result<Inbound, Reject>> {
    Some(match msg {
        MavMessage::VFR_HUD(m) => vfr_hud_in(m),
        MavMessage::EXTENDED_SYS_STATE(m) => Ok(Inbound::ExtendedSysState {
            landed_state: m.landed_state as u8,
        }),
        MavMessage::EKF_STATUS_REPORT(m) => Ok(Inbound::EkfStatus {
            flags: m.flags.bits(),
        }),
        MavMessage::PID_TUNING(m) => pid_tuning(m),
        MavMessage::NAV_CONTROLLER_OUTPUT(m) => nav_controller_output(m),
        MavMessage::SCALED_PRESSURE(m) => scaled_pressure(m),
        MavMessage::GLOBAL_POSITION_INT(m) => Ok(Inbound::GlobalPosition {
            time_us: m.time_boot_ms as u64 * 1000,
            vz_m_s: m.vz as f64 * 0.01,
            relative_alt_m: m.relative_alt as f64 * 1e-3,
        }),
        MavMessage::CURRENT_MODE(m) => Ok(Inbound::CurrentMode {
            custom_mode: m.custom_mode,
        }),
        _ => return None,
    })
}

fn vfr_hud_in(m: &d::VFR_HUD_DATA) -> Result<Inbound, Reject> {
    Ok(Inbound::VfrHud {
        airspeed_m_s: bounded("VFR_HUD.airspeed", m.airspeed, MAX_SPEED_M_S)?,
        groundspeed_m_s: bounded("VFR_HUD.groundspeed", m.groundspeed, MAX_SPEED_M_S)?,
        climb_m_s: bounded("VFR_HUD.climb", m.climb, MAX_SPEED_M_S)?,
        throttle_frac: (m.throttle as f64 * 0.01).min(1.0),
    })
}

fn pid_tuning(m: &d::PID_TUNING_DATA) -> Result<Inbound, Reject> {
    use d::PidTuningAxis as A;
    let axis = match m.axis {
        A::PID_TUNING_ROLL => 0,
        A::PID_TUNING_PITCH => 1,
        A::PID_TUNING_YAW => 2,
        _ => return Ok(Inbound::Other(d::PID_TUNING_DATA::ID)),
    };
    let rate = |name, v: f32| bounded(name, v, MAX_RATE_RAD_S.to_degrees()).map(f64::to_radians);
    Ok(Inbound::PidTuning {
        axis,
        desired_rad_s: rate("PID_TUNING.desired", m.desired)?,
        achieved_rad_s: rate("PID_TUNING.achieved", m.achieved)?,
    })
}

fn nav_controller_output(m: &d::NAV_CONTROLLER_OUTPUT_DATA) -> Result<Inbound, Reject> {
    let angle = |name, v: f32| bounded(name, v, 180.0).map(f64::to_radians);
    Ok(Inbound::NavController {
        roll_rad: angle("NAV_CONTROLLER_OUTPUT.nav_roll", m.nav_roll)?,
        pitch_rad: angle("NAV_CONTROLLER_OUTPUT.nav_pitch", m.nav_pitch)?,
    })
}

fn scaled_pressure(m: &d::SCALED_PRESSURE_DATA) -> Result<Inbound, Reject> {
    let p_hpa = finite("SCALED_PRESSURE.press_abs", m.press_abs as f64)?;
    if !(p_hpa > 0.0 && p_hpa <= 2000.0) {
        return Err(Reject::Absurd("SCALED_PRESSURE.press_abs"));
    }
    let t_k = m.temperature as f64 * 0.01 + 273.15;
    if t_k < 100.0 {
        return Err(Reject::Absurd("SCALED_PRESSURE.temperature"));
    }
    Ok(Inbound::Pressure {
        time_us: m.time_boot_ms as u64 * 1000,
        press_abs_pa: p_hpa * 100.0,
        temperature_k: t_k,
    })
}

/// VFR_HUD of the built-in SITL: airspeed = groundspeed (m/s, no wind), climb (m/s, up),
/// throttle 0..1 → %.
pub fn vfr_hud(airspeed_m_s: f64, climb_m_s: f64, throttle_frac: f64) -> MavMessage {
    MavMessage::VFR_HUD(d::VFR_HUD_DATA {
        airspeed: airspeed_m_s as f32,
        groundspeed: airspeed_m_s as f32,
        climb: climb_m_s as f32,
        throttle: (throttle_frac.clamp(0.0, 1.0) * 100.0).round() as u16,
        ..Default::default()
    })
}

/// EKF_STATUS_REPORT with the given EKF_STATUS_FLAGS bits and zero variances.
pub fn ekf_status_report(flags: u16) -> MavMessage {
    MavMessage::EKF_STATUS_REPORT(d::EKF_STATUS_REPORT_DATA {
        flags: d::EkfStatusFlags::from_bits_truncate(flags),
        ..Default::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::decode;

    #[test]
    fn units_are_converted_here() {
        let m = MavMessage::VFR_HUD(d::VFR_HUD_DATA {
            airspeed: 22.5,
            groundspeed: 20.0,
            throttle: 55,
            climb: -1.5,
            ..Default::default()
        });
        assert_eq!(
            decode(&m),
            Ok(Inbound::VfrHud {
                airspeed_m_s: 22.5,
                groundspeed_m_s: 20.0,
                climb_m_s: -1.5,
                throttle_frac: 0.55
            })
        );
        let m = MavMessage::PID_TUNING(d::PID_TUNING_DATA {
            axis: d::PidTuningAxis::PID_TUNING_PITCH,
            desired: 90.0,
            achieved: -45.0,
            ..Default::default()
        });
        match decode(&m) {
            Ok(Inbound::PidTuning {
                axis: 1,
                desired_rad_s,
                achieved_rad_s,
            }) => {
                assert!((desired_rad_s - std::f64::consts::FRAC_PI_2).abs() < 1e-6);
                assert!((achieved_rad_s + std::f64::consts::FRAC_PI_4).abs() < 1e-6);
            }
            other => panic!("{other:?}"),
        }
        let m = MavMessage::SCALED_PRESSURE(d::SCALED_PRESSURE_DATA {
            time_boot_ms: 1500,
            press_abs: 1013.25,
            temperature: 1500,
            ..Default::default()
        });
        match decode(&m) {
            Ok(Inbound::Pressure {
                time_us: 1_500_000,
                press_abs_pa,
                temperature_k,
            }) => {
                assert!((press_abs_pa - 101_325.0).abs() < 0.1);
                assert!((temperature_k - 288.15).abs() < 1e-9);
            }
            other => panic!("{other:?}"),
        }
        let m = MavMessage::NAV_CONTROLLER_OUTPUT(d::NAV_CONTROLLER_OUTPUT_DATA {
            nav_roll: 30.0,
            nav_pitch: -10.0,
            ..Default::default()
        });
        assert!(
            matches!(decode(&m), Ok(Inbound::NavController { roll_rad, pitch_rad })
            if (roll_rad - 30f64.to_radians()).abs() < 1e-6 && (pitch_rad + 10f64.to_radians()).abs() < 1e-6)
        );
        let m = MavMessage::GLOBAL_POSITION_INT(d::GLOBAL_POSITION_INT_DATA {
            time_boot_ms: 2,
            vz: -250,
            relative_alt: 12_345,
            ..Default::default()
        });
        assert_eq!(
            decode(&m),
            Ok(Inbound::GlobalPosition {
                time_us: 2000,
                vz_m_s: -2.5,
                relative_alt_m: 12.345,
            })
        );
        let m = MavMessage::CURRENT_MODE(d::CURRENT_MODE_DATA {
            custom_mode: 0x0504_0000,
            intended_custom_mode: 0x0304_0000,
            ..Default::default()
        });
        assert_eq!(
            decode(&m),
            Ok(Inbound::CurrentMode {
                custom_mode: 0x0504_0000
            })
        );
    }

    #[test]
    fn absurd_air_data_is_refused() {
        let m = MavMessage::VFR_HUD(d::VFR_HUD_DATA {
            airspeed: f32::NAN,
            ..Default::default()
        });
        assert_eq!(decode(&m), Err(Reject::NonFinite("VFR_HUD.airspeed")));
        let m = MavMessage::SCALED_PRESSURE(d::SCALED_PRESSURE_DATA {
            press_abs: 0.0,
            ..Default::default()
        });
        assert!(decode(&m).is_err());
        let m = MavMessage::PID_TUNING(d::PID_TUNING_DATA {
            axis: d::PidTuningAxis::PID_TUNING_ROLL,
            desired: 1e6,
            ..Default::default()
        });
        assert_eq!(decode(&m), Err(Reject::Absurd("PID_TUNING.desired")));
        let m = MavMessage::PID_TUNING(d::PID_TUNING_DATA {
            axis: d::PidTuningAxis::PID_TUNING_ACCZ,
            ..Default::default()
        });
        assert_eq!(decode(&m), Ok(Inbound::Other(194)));
    }

    #[test]
    fn the_sitls_messages_decode_to_what_was_encoded() {
        assert_eq!(
            decode(&vfr_hud(21.5, 0.0, 0.5)),
            Ok(Inbound::VfrHud {
                airspeed_m_s: 21.5,
                groundspeed_m_s: 21.5,
                climb_m_s: 0.0,
                throttle_frac: 0.5
            })
        );
        assert_eq!(
            decode(&ekf_status_report(0x033f)),
            Ok(Inbound::EkfStatus { flags: 0x033f })
        );
    }
}
