//! The companion's composition: admission counters, the autopilot filter, monitor vs rates
//! output and staleness.

use super::*;
use crate::dialect::MavMessage;
use crate::mapping::{self, ids, GyroSource, Inbound};

fn comp(mode: OutputMode) -> Companion {
    Companion::new(Airframe::cao2019(), &Config::default(), mode).unwrap()
}

fn hb(c: &mut Companion, out: &mut Vec<MavMessage>) {
    c.on_message(
        0.0,
        1,
        1,
        &Inbound::Heartbeat {
            autopilot: AutopilotKind::MavftcSitl,
            is_vehicle: true,
            custom_mode: SITL_MARKER,
            armed: true,
            system_status: 4,
        },
        out,
    );
}

const SITL_MARKER: u32 = mapping::SITL_MODE_MARKER;

fn gyro(c: &mut Companion, now: f64, t_us: u64, out: &mut Vec<MavMessage>) {
    c.on_message(
        now,
        1,
        1,
        &Inbound::Gyro {
            time_us: t_us,
            rates_rad_s: Vec3::new(0.01, 0.0, 0.0),
            source: GyroSource::HighresImu,
            accel_m_s2: None,
        },
        out,
    );
}

#[test]
fn waits_for_heartbeat_then_counts_duplicates_reordering_and_gaps() {
    let mut c = comp(OutputMode::Monitor);
    let mut out = Vec::new();
    gyro(&mut c, 0.0, 1000, &mut out);
    assert_eq!(c.counters().before_heartbeat, 1);
    hb(&mut c, &mut out);
    c.on_message(
        0.0,
        1,
        1,
        &Inbound::Servo {
            time_us: 0,
            pwm_us: [1500; 16],
        },
        &mut out,
    );
    gyro(&mut c, 0.01, 10_000, &mut out);
    gyro(&mut c, 0.02, 14_000, &mut out);
    gyro(&mut c, 0.02, 14_000, &mut out); // duplicate
    gyro(&mut c, 0.03, 12_000, &mut out); // older
    gyro(&mut c, 0.04, 18_000, &mut out);
    gyro(&mut c, 0.5, 418_000, &mut out); // 400 ms gap > 100 ms
    assert_eq!(c.counters().gyro_samples, 4);
    assert_eq!(c.counters().duplicates, 1);
    assert_eq!(c.counters().out_of_order, 1);
    assert_eq!(c.counters().gap_resets, 1);
}

#[test]
fn only_the_autopilots_telemetry_is_used() {
    let mut c = comp(OutputMode::Monitor);
    let mut out = Vec::new();
    hb(&mut c, &mut out);
    c.on_message(
        0.0,
        7,
        1,
        &Inbound::Gyro {
            time_us: 5,
            rates_rad_s: Vec3::zeros(),
            source: GyroSource::HighresImu,
            accel_m_s2: None,
        },
        &mut out,
    );
    assert_eq!(c.counters().wrong_target, 1);
    assert_eq!(c.counters().gyro_samples, 0);
}

#[test]
fn monitor_never_commands_and_rates_stops_on_stale_data() {
    let mut out = Vec::new();
    let mut m = comp(OutputMode::Monitor);
    hb(&mut m, &mut out);
    for k in 0..100u64 {
        gyro(&mut m, k as f64 * 0.004, 1000 + k * 4000, &mut out);
        m.on_tick(k as f64 * 0.004, &mut out);
    }
    assert!(!out.iter().any(|x| matches!(x, MavMessage::SET_ATTITUDE_TARGET(_) | MavMessage::COMMAND_LONG(_) if !matches!(x, MavMessage::COMMAND_LONG(c) if c.command as u32 == ids::CMD_SET_MESSAGE_INTERVAL))));
    assert_eq!(m.counters().setpoints_sent, 0);

    let mut r = comp(OutputMode::Rates);
    out.clear();
    hb(&mut r, &mut out);
    for k in 0..50u64 {
        gyro(&mut r, k as f64 * 0.004, 1000 + k * 4000, &mut out);
    }
    assert_eq!(r.counters().setpoints_sent, 50);
    // No data for 300 ms: stale → STATUSTEXT, no more setpoints until fresh data.
    out.clear();
    r.on_tick(0.2 + 0.3, &mut out);
    assert!(!r.sending());
    assert!(out.iter().any(|x| matches!(x, MavMessage::STATUSTEXT(_))));
    assert_eq!(r.counters().telemetry_losses, 1);
    gyro(&mut r, 0.6, 1000 + 50 * 4000 + 500_000, &mut out);
    assert!(r.sending());
}

/// The gyro at `t_us` without an accelerometer, with the servo and airspeed beside it, and the
/// attitude when `with_attitude`.
fn flying_sample(c: &mut Companion, t_us: u64, with_attitude: bool, out: &mut Vec<MavMessage>) {
    let now = t_us as f64 * 1e-6;
    let servo = Inbound::Servo {
        time_us: t_us,
        pwm_us: [1500; 16],
    };
    let air = Inbound::VfrHud {
        airspeed_m_s: 22.0,
        groundspeed_m_s: 22.0,
        climb_m_s: 0.0,
        throttle_frac: 0.5,
    };
    c.on_message(now, 1, 1, &servo, out);
    c.on_message(now, 1, 1, &air, out);
    if with_attitude {
        let att = Inbound::Attitude {
            time_us: t_us,
            euler_rad: Vec3::new(0.3, 0.05, 0.0),
        };
        c.on_message(now, 1, 1, &att, out);
    }
    gyro(c, now, t_us, out);
}

/// Defaults, with the airframe's channel map (no parameter download to wait for).
fn airframe_map() -> Config {
    let mut cfg = Config::default();
    cfg.companion.channel_map = params::ChannelMapSource::Airframe;
    cfg
}

fn said(out: &[MavMessage], prefix: &str) -> usize {
    out.iter()
        .filter(|m| match m {
            MavMessage::STATUSTEXT(s) => s.text.to_str().is_ok_and(|t| t.starts_with(prefix)),
            _ => false,
        })
        .count()
}

/// A companion beside the built-in SITL with `airframe` (TOML text), the airframe's channel
/// map, that has flown 10 samples with an ATTITUDE and then 10 without one (a 1 s gap between).
fn flown(airframe: &str) -> [(Counters, Vec<MavMessage>); 2] {
    let af = Airframe::from_toml_str(airframe, std::path::Path::new("airframe.toml")).unwrap();
    let mut c = Companion::new(af, &airframe_map(), OutputMode::Monitor).unwrap();
    let mut out = Vec::new();
    hb(&mut c, &mut out);
    for k in 0..10 {
        flying_sample(&mut c, 1_000_000 + k * 20_000, true, &mut out);
    }
    let first = (c.counters(), out.clone());
    for k in 10..20 {
        flying_sample(&mut c, 2_000_000 + k * 20_000, false, &mut out);
    }
    [first, (c.counters(), out)]
}

#[test]
fn the_specific_force_fallbacks_are_counted_and_said_when_they_change() {
    // An accelerometer airframe on a link without one: the steady-flight estimate while an
    // ATTITUDE comes, level flight when it stops; each said once as it begins. A
    // steady-flight airframe with an ATTITUDE needs nothing; without one it is level flight.
    let [(c1, o1), (c2, o2)] = flown(include_str!(
        "../../../../airframes/arduplane-plane.identified.toml"
    ));
    assert_eq!((c1.no_specific_force, c2.no_specific_force), (10, 20));
    assert_eq!(said(&o1, "FTC no accel: model at steady-flight force"), 1);
    assert_eq!(said(&o2, "FTC no accel: model assumes level flight"), 1);
    let [(c1, o1), (c2, o2)] = flown(include_str!(
        "../../../../airframes/arduplane-plane.steady.toml"
    ));
    assert_eq!((c1.no_specific_force, c2.no_specific_force), (0, 10));
    assert_eq!(said(&o1, "FTC no a"), 0);
    assert_eq!(said(&o2, "FTC no attitude: model assumes level flight"), 1);
}
