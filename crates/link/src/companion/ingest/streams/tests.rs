use super::*;

const RATES: Rates = Rates {
    fast_hz: 250.0,
    slow_hz: 10.0,
    min_hz: 10.0,
};

/// (message id, interval µs) of each SET_MESSAGE_INTERVAL in `out`.
fn asked(out: &[MavMessage]) -> Vec<(u32, u64)> {
    out.iter()
        .filter_map(|m| match m {
            MavMessage::COMMAND_LONG(c) => Some((c.param1 as u32, c.param2.round() as u64)),
            _ => None,
        })
        .collect()
}

/// An autopilot that refuses intervals below `min_us` and the ids in `unknown`, answering
/// each request in order; runs ticks of 10 ms until the outcome, returns it with every
/// request seen.
fn against(
    min_us: u64,
    unknown: &[u32],
    silent: &[u32],
    s: &mut Streams,
) -> (Outcome, Vec<(u32, u64)>) {
    let mut seen = Vec::new();
    for k in 0..2_000 {
        let now = k as f64 * 0.01;
        let mut out = Vec::new();
        let o = s.request(now, (1, 1), &RATES, &mut out);
        for (id, us) in asked(&out) {
            seen.push((id, us));
            if silent.contains(&id) {
                continue;
            }
            let ok = us >= min_us && !unknown.contains(&id);
            if !ok && !unknown.contains(&id) {
                s.on_text(&format!(
                    "Requested rate for message ID {id} too fast. Increase SCHED_LOOP_RATE"
                ));
            }
            let r = if ok {
                ids::RESULT_ACCEPTED
            } else {
                ids::RESULT_DENIED
            };
            s.on_ack(r, &RATES);
        }
        if let Some(o) = o {
            return (o, seen);
        }
    }
    panic!("no outcome: {seen:?}");
}

#[test]
fn arduplane_at_50_hz_settles_at_40_hz() {
    let mut s = Streams::default();
    let (o, seen) = against(25_000, &[], &[], &mut s);
    let lead: Vec<u64> = seen
        .iter()
        .filter(|r| r.0 == ids::HIGHRES_IMU)
        .map(|r| r.1)
        .collect();
    assert_eq!(
        lead,
        [4_000, 8_000, 16_000, 32_000, 24_000, 28_000, 26_000, 25_000]
    );
    for id in FAST {
        assert_eq!(s.granted_hz(id), Some(40.0), "{}", name(id));
    }
    for id in SLOW {
        assert_eq!(s.granted_hz(id), Some(10.0), "{}", name(id));
    }
    // The followers were each asked once, at the leader's rate.
    assert_eq!(seen.len(), lead.len() + FAST.len() - 1 + SLOW.len());
    assert_eq!(o.text, "mavftc: streams 40 Hz (250 refused)");
    assert_eq!(o.severity, 4);
    assert!(o.detail.is_empty());
    let c = s.counts();
    assert_eq!(
        (c.granted, c.given_up),
        ((FAST.len() + SLOW.len()) as u64, 0)
    );
    assert_eq!((c.fast_interval_us, c.slow_interval_us), (25_000, 100_000));
    assert_eq!(c.too_fast_texts, 4);
}

#[test]
fn px4_grants_at_once_and_unknown_messages_are_given_up_quietly() {
    let mut s = Streams::default();
    let unknown = [PID_TUNING, EKF_STATUS_REPORT, d::VFR_HUD_DATA::ID];
    let (o, seen) = against(1_000, &unknown, &[], &mut s);
    assert_eq!(
        seen.len(),
        FAST.len() + SLOW.len(),
        "each asked once; the slow leader given up hands over"
    );
    assert_eq!(s.granted_hz(ids::HIGHRES_IMU), Some(250.0));
    assert_eq!(s.state(PID_TUNING), Some(State::GaveUp(GaveUp::Refused)));
    assert_eq!(
        s.granted_hz(d::EXTENDED_SYS_STATE_DATA::ID),
        Some(10.0),
        "the next slow leader"
    );
    assert_eq!(o.text, "mavftc: streams 250 Hz, 3 not granted");
    assert_eq!(o.severity, 6);
    assert_eq!(
        o.detail,
        "mavftc: streams not granted: VFR_HUD (refused), PID_TUNING (refused), EKF_STATUS_REPORT (refused)"
    );
}

#[test]
fn a_request_never_acked_is_retried_three_times_then_not_an_error() {
    let mut s = Streams::default();
    let (o, seen) = against(25_000, &[], &[ids::ATTITUDE_TARGET], &mut s);
    let tries = seen.iter().filter(|r| r.0 == ids::ATTITUDE_TARGET).count();
    assert_eq!(tries, MAX_TRIES as usize);
    assert_eq!(
        s.state(ids::ATTITUDE_TARGET),
        Some(State::GaveUp(GaveUp::NoAck))
    );
    assert_eq!(s.granted_hz(ids::ATTITUDE), Some(40.0));
    assert_eq!(o.text, "mavftc: streams 40 Hz (250 refused), 1 not granted");
    assert_eq!(
        o.detail,
        "mavftc: streams not granted: ATTITUDE_TARGET (no ACK)"
    );
}

#[test]
fn a_leader_refused_down_to_the_floor_hands_over() {
    // HIGHRES_IMU not streamed at all: 250 … 15.6 Hz, then the floor 10 Hz, then given up;
    // ATTITUDE leads next and is granted at once.
    let mut s = Streams::default();
    let (o, seen) = against(1_000, &[ids::HIGHRES_IMU], &[], &mut s);
    let lead: Vec<u64> = seen
        .iter()
        .filter(|r| r.0 == ids::HIGHRES_IMU)
        .map(|r| r.1)
        .collect();
    assert_eq!(lead, [4_000, 8_000, 16_000, 32_000, 64_000, 100_000]);
    assert_eq!(s.granted_hz(ids::ATTITUDE), Some(250.0));
    assert_eq!(o.severity, 4);
    assert!(o.text.ends_with(", 1 not granted"), "{}", o.text);
}

#[test]
fn a_lost_ack_after_the_too_fast_text_counts_as_refused() {
    let mut s = Streams::default();
    let mut out = Vec::new();
    s.request(0.0, (1, 1), &RATES, &mut out);
    s.on_text("Requested rate for message ID 105 too fast. Increase SCHED_LOOP_RATE");
    out.clear();
    s.request(1.0, (1, 1), &RATES, &mut out);
    assert!(
        asked(&out).contains(&(ids::HIGHRES_IMU, 8_000)),
        "{:?}",
        asked(&out)
    );
}

#[test]
fn the_too_fast_text_is_parsed() {
    assert_eq!(
        too_fast_id("Requested rate for message ID 30 too fast. Increase SCHED_LOOP_RATE"),
        Some(30)
    );
    assert_eq!(
        too_fast_id("Requested rate for message ID 30 too fast. Increas"),
        Some(30)
    );
    assert_eq!(
        too_fast_id("Requested rate for message ID x too fast"),
        None
    );
    assert_eq!(too_fast_id("PreArm: Gyros inconsistent"), None);
    assert_eq!(hz_text(40.0), "40");
    assert_eq!(hz_text(31.25), "31.25");
    assert_eq!(hz_text(1e6 / 24_000.0), "41.67");
}

#[test]
fn a_new_target_starts_again() {
    let mut s = Streams::default();
    let _ = against(25_000, &[], &[], &mut s);
    let mut out = Vec::new();
    s.request(100.0, (2, 1), &RATES, &mut out);
    assert!(asked(&out).contains(&(ids::HIGHRES_IMU, 4_000)));
    assert_eq!(s.granted_hz(ids::HIGHRES_IMU), None);
}
