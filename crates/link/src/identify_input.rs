//! Flight log → [`Series`] for `mavftc identify`.
//!
//! Input: an iterator of `(log_time_us, MavHeader, MavMessage)` in log order (a tlog's receive
//! time in µs and the decoded frame) and the template (its surfaces' servo channels and
//! min/trim/max µs). Messages used: HIGHRES_IMU (gyro rad/s, accel m/s², body FRD, stamped
//! with its `time_usec`), else SCALED_IMU (mrad/s, mG) when no HIGHRES_IMU is in the log;
//! SERVO_OUTPUT_RAW port 0 (µs, its `time_usec`); VFR_HUD airspeed (m/s); SCALED_PRESSURE
//! (density ρ = p/(R T), p from `press_abs` hPa, T from `temperature` c°C); HEARTBEAT of
//! component 1 (armed flag).
//!
//! Output: one [`Series`] sample per gyro sample (time s on the vehicle's boot clock),
//! resampled: servo command = the last SERVO_OUTPUT_RAW at or before the sample (zero-order
//! hold, as the servo lag model assumes), airspeed, density and armed = the last received
//! (messages without a vehicle time stamp are placed by their log time minus the latest
//! log-minus-vehicle offset of the gyro messages). A sample is valid when armed and every input
//! is present and in range; pwm → rad by [`ServoCalibration::us_to_rad`]. Density defaults to
//! the template's ρ0 until a SCALED_PRESSURE arrives.
//!
//! Specific force: the IMU's accelerometer, unless the template's `specific_force_source` is
//! `"steady_flight"`: then the steady-flight specific force of the last ATTITUDE (roll, pitch;
//! `time_boot_ms`) at or before the sample, the sample's gyro and airspeed
//! ([`mavftc_core::kinematics::steady_flight_specific_force`]); a sample without an ATTITUDE
//! of at most 0.2 s before it is invalid. The gyro still comes from HIGHRES_IMU or SCALED_IMU:
//! a log of the accelerometer-free link itself (ATTITUDE's rates only) cannot be identified, so
//! identify on a flight of the same aircraft whose log has them (a tlog with IMU streams, or
//! its DataFlash `.BIN`).

use crate::dialect::MavMessage;
use mavftc_core::airframe::SpecificForceSource;
use mavftc_core::identify::{Series, Template};
use mavftc_core::kinematics::steady_flight_specific_force;
use mavftc_core::Vec3;
use mavlink_core::MavHeader;

/// Why a log gave no series.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    #[error("log has no gyro samples (HIGHRES_IMU or SCALED_IMU)")]
    NoGyro,
    #[error("log has no SERVO_OUTPUT_RAW")]
    NoServo,
}

const R_AIR: f64 = 287.05;

/// Oldest ATTITUDE (µs before the gyro sample) the steady-flight specific force is built from:
/// two periods of a 10 Hz stream; an older one leaves the sample invalid.
const ATTITUDE_MAX_AGE_US: u64 = 200_000;

#[derive(Default)]
struct Collected {
    imu: Vec<(u64, Vec3, Vec3)>,
    scaled_imu: Vec<(u64, Vec3, Vec3)>,
    servo: Vec<(u64, [u16; 16])>,
    airspeed: Vec<(u64, f64)>,
    /// (vehicle µs, Euler ZYX rad).
    attitude: Vec<(u64, Vec3)>,
    density: Vec<(u64, f64)>,
    armed: Vec<(u64, bool)>,
}

fn collect<I: IntoIterator<Item = (u64, MavHeader, MavMessage)>>(msgs: I) -> Collected {
    let mut c = Collected::default();
    let mut offset: Option<i64> = None;
    let vt = |log: u64, off: Option<i64>| off.map(|o| (log as i64 - o).max(0) as u64);
    for (log_us, hdr, msg) in msgs {
        match msg {
            MavMessage::HIGHRES_IMU(m) => {
                offset = Some(log_us as i64 - m.time_usec as i64);
                let g = Vec3::new(m.xgyro as f64, m.ygyro as f64, m.zgyro as f64);
                let a = Vec3::new(m.xacc as f64, m.yacc as f64, m.zacc as f64);
                c.imu.push((m.time_usec, g, a));
            }
            MavMessage::SCALED_IMU(m) => {
                let t = m.time_boot_ms as u64 * 1000;
                let g = Vec3::new(m.xgyro as f64, m.ygyro as f64, m.zgyro as f64) * 1e-3;
                let a = Vec3::new(m.xacc as f64, m.yacc as f64, m.zacc as f64) * 9.80665e-3;
                c.scaled_imu.push((t, g, a));
            }
            MavMessage::SERVO_OUTPUT_RAW(m) if m.port == 0 => c
                .servo
                .push((m.time_usec as u64, crate::mapping::servo_channels(&m))),
            MavMessage::ATTITUDE(m) => c.attitude.push((
                m.time_boot_ms as u64 * 1000,
                Vec3::new(m.roll as f64, m.pitch as f64, m.yaw as f64),
            )),
            MavMessage::VFR_HUD(m) => {
                if let Some(t) = vt(log_us, offset) {
                    c.airspeed.push((t, m.airspeed as f64));
                }
            }
            MavMessage::SCALED_PRESSURE(m) => {
                let (p, temp) = (
                    m.press_abs as f64 * 100.0,
                    m.temperature as f64 / 100.0 + 273.15,
                );
                if let (Some(t), true) = (vt(log_us, offset), temp > 150.0) {
                    c.density.push((t, p / (R_AIR * temp)));
                }
            }
            MavMessage::HEARTBEAT(m) if hdr.component_id == 1 => {
                if let Some(t) = vt(log_us, offset) {
                    let armed = m
                        .base_mode
                        .contains(crate::dialect::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED);
                    c.armed.push((t, armed));
                }
            }
            _ => {}
        }
    }
    c
}

/// The last entry (time, value) at or before `t` in a time-sorted list, advancing `i`.
fn last_entry_at<T: Copy>(v: &[(u64, T)], i: &mut usize, t: u64) -> Option<(u64, T)> {
    while *i + 1 < v.len() && v[*i + 1].0 <= t {
        *i += 1;
    }
    v.get(*i).filter(|e| e.0 <= t).copied()
}

/// The last value at or before `t` in a time-sorted list, advancing `i`.
fn last_at<T: Copy>(v: &[(u64, T)], i: &mut usize, t: u64) -> Option<T> {
    last_entry_at(v, i, t).map(|e| e.1)
}

/// Build the identification series of a log; see the module documentation.
pub fn series_from_messages<I>(msgs: I, template: &Template) -> Result<Series, InputError>
where
    I: IntoIterator<Item = (u64, MavHeader, MavMessage)>,
{
    let mut c = collect(msgs);
    let mut imu = if c.imu.is_empty() {
        std::mem::take(&mut c.scaled_imu)
    } else {
        std::mem::take(&mut c.imu)
    };
    if imu.is_empty() {
        return Err(InputError::NoGyro);
    }
    if c.servo.is_empty() {
        return Err(InputError::NoServo);
    }
    imu.sort_by_key(|e| e.0);
    imu.dedup_by_key(|e| e.0);
    for v in [&mut c.airspeed, &mut c.density] {
        v.sort_by_key(|e| e.0);
    }
    c.attitude.sort_by_key(|e| e.0);
    let steady = template.normalised.specific_force_source == SpecificForceSource::SteadyFlight;
    c.servo.sort_by_key(|e| e.0);
    c.armed.sort_by_key(|e| e.0);
    let ns = template.surfaces.len();
    let rho0 = template.normalised.reference_density_kg_m3;
    let mut s = Series {
        deflection_rad: vec![Vec::with_capacity(imu.len()); ns],
        ..Series::default()
    };
    let (mut is, mut ia, mut id, mut iarm, mut iatt) = (0, 0, 0, 0, 0);
    for (t, g, a) in imu {
        // The attitude the sample is paired with: the last, if at most ATTITUDE_MAX_AGE_US old.
        let att = last_entry_at(&c.attitude, &mut iatt, t)
            .filter(|(ta, _)| t.saturating_sub(*ta) <= ATTITUDE_MAX_AGE_US)
            .map(|(_, e)| e);
        let pwm = last_at(&c.servo, &mut is, t);
        let v = last_at(&c.airspeed, &mut ia, t);
        let rho = last_at(&c.density, &mut id, t).unwrap_or(rho0);
        let armed = last_at(&c.armed, &mut iarm, t).unwrap_or(false);
        let mut ok = armed && v.is_some_and(|v| v.is_finite()) && (0.3..2.0).contains(&rho);
        for (j, srf) in template.surfaces.iter().enumerate() {
            let ch = srf.servo.channel as usize;
            let d = pwm
                .and_then(|p| p.get(ch.wrapping_sub(1)).copied())
                .and_then(|us| srf.servo.us_to_rad(us as f64));
            ok &= d.is_some();
            s.deflection_rad[j].push(d.unwrap_or(0.0));
        }
        let a = if steady {
            ok &= att.is_some();
            steady_flight_specific_force(&att.unwrap_or_default(), &g, v.unwrap_or(0.0))
        } else {
            a
        };
        ok &= g.iter().chain(a.iter()).all(|x| x.is_finite());
        s.time_s.push(t as f64 * 1e-6);
        s.gyro_rad_s.push(g);
        s.specific_force_m_s2.push(a);
        s.airspeed_m_s.push(v.unwrap_or(0.0));
        s.density_kg_m3.push(rho);
        s.valid.push(ok);
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dialect as d;
    use crate::mapping::air::vfr_hud;
    use crate::mapping::telemetry::{attitude, highres_imu_with_accel, servo_output_raw};

    const TEMPLATE: &str = include_str!("../../../airframes/arduplane-plane.toml");

    fn armed() -> MavMessage {
        MavMessage::HEARTBEAT(d::HEARTBEAT_DATA {
            base_mode: d::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
            ..Default::default()
        })
    }

    /// A banked, pitched flight at 20 m/s: the accelerometer reads something else than the
    /// steady-flight estimate, and ATTITUDE starts only after the first gyro sample.
    fn log() -> Vec<(u64, MavHeader, MavMessage)> {
        let hdr = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 0,
        };
        let (e, w) = (Vec3::new(0.5, 0.1, 0.0), Vec3::new(0.02, 0.15, 0.25));
        let mut out = vec![(0, hdr, armed())];
        for k in 0..5u64 {
            let t_us = 1_000_000 + k * 20_000;
            let a = Vec3::new(0.3, 1.0, -11.0);
            out.push((t_us, hdr, highres_imu_with_accel(t_us, &w, &a)));
            out.push((t_us, hdr, servo_output_raw(t_us, &[1500; 16])));
            out.push((t_us, hdr, vfr_hud(20.0, 0.0, 0.5)));
            if k == 0 {
                out.push((t_us, hdr, armed()));
            } else {
                out.push((t_us, hdr, attitude((t_us / 1000) as u32, &e, &w)));
            }
        }
        out
    }

    #[test]
    fn the_steady_flight_source_replaces_the_accelerometer_and_needs_an_attitude() {
        let mut tpl = Template::from_toml_str(TEMPLATE).unwrap();
        let measured = series_from_messages(log(), &tpl).unwrap();
        assert!(measured.specific_force_m_s2.iter().all(|a| a[2] == -11.0));
        tpl.normalised.specific_force_source = SpecificForceSource::SteadyFlight;
        let steady = series_from_messages(log(), &tpl).unwrap();
        let want = steady_flight_specific_force(
            &Vec3::new(0.5, 0.1, 0.0),
            &Vec3::new(0.02, 0.15, 0.25),
            20.0,
        );
        // The first sample has no ATTITUDE yet: invalid in the steady form only.
        assert!(measured.valid[0] && !steady.valid[0], "{:?}", steady.valid);
        for k in 1..steady.len() {
            assert!(steady.valid[k]);
            assert!((steady.specific_force_m_s2[k] - want).norm() < 1e-5, "{k}");
        }
    }
}
