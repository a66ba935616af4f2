use super::*;
use crate::dialect::*;
use mavlink_core::MavHeader;

fn hb(sys: u8, comp: u8, t_us: u64) -> TlogMessage {
    TlogMessage {
        time_us: t_us,
        header: MavHeader {
            system_id: sys as u32,
            component_id: comp,
            sequence: 0,
        },
        msg: MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_FIXED_WING,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        }),
        version: mavlink_core::MavlinkVersion::V2,
    }
}

/// Ticks on the log's clock (one per 10 ms, the first at the first record), own frames
/// skipped, and the same input gives the same report.
#[test]
fn ticks_follow_the_log_clock_and_own_frames_are_skipped() {
    let t0 = 1_700_000_000_000_000u64;
    let recs: Vec<TlogMessage> = (0..=20)
        .map(|k| hb(1, 1, t0 + k * 100_000))
        .chain([hb(1, 191, t0 + 2_000_000)])
        .collect();
    let cfg = Config::default();
    let af = Airframe::cao2019();
    let r = replay(recs.clone(), af.clone(), &cfg, &ReplayOptions::default()).unwrap();
    assert_eq!(r.report.ticks, 201, "ticks at 0, 0.01, …, 2.00 s");
    assert_eq!(r.report.messages_in, 21);
    assert_eq!(r.report.own_frames_skipped, 1);
    assert!((r.report.log_duration_s - 2.0).abs() < 1e-9);
    assert_eq!(
        r.report.out_by_name.get("HEARTBEAT"),
        Some(&3),
        "1 Hz: at 0, 1, 2 s"
    );
    let again = replay(recs, af, &cfg, &ReplayOptions::default()).unwrap();
    assert_eq!(r.report, again.report);
    let bad = ReplayOptions {
        tick_period_s: 0.0,
        ..ReplayOptions::default()
    };
    assert!(replay(Vec::new(), Airframe::cao2019(), &cfg, &bad).is_err());
}
