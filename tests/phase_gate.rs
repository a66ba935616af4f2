//! The flight-phase gate end to end over loopback UDP: the built-in SITL's face (the fake
//! autopilot of `common::fake_ap`) flies, its HEARTBEAT and VFR_HUD rewritten by this test to
//! say "disarmed, on the ground, 0 m/s" where a case needs it, with an aileron hard-over
//! injected in the SITL; the companion (`mavftc run` logic, rates mode, default settings).
//!
//! - disarmed on the ground: no judgement, no declaration, "FTC: detector disarmed" said once;
//! - armed after the ground phase: the detector arms `phase_settle_s` later ("FTC: detector
//!   armed" once) and the hard-over injected after that is detected;
//! - a companion started with the vehicle already flying arms at once and detects as before.

mod common;

use common::fake_ap::{CompanionUnderTest, FakeAutopilot};
use mavftc::config::Config;
use mavftc::link::companion::OutputMode;
use mavftc::link::dialect::{self as d, MavMessage};
use mavftc::link::run::RunSummary;

/// Aileron (surface slot 0) hard-over, 0.35 rad, step, at once.
fn hard_over(ap: &mut FakeAutopilot) {
    let mut out = Vec::new();
    ap.ap
        .ftc_inject(&[0.0, 0.0, 2.0, 0.35, 0.0, 0.0, 0.0], &mut out);
    assert!(
        out.iter().any(|m| matches!(m, MavMessage::COMMAND_ACK(a)
            if a.result == d::MavResult::MAV_RESULT_ACCEPTED)),
        "{out:?}"
    );
}

/// The SITL's telemetry as an aircraft disarmed on the ground would send it.
fn on_the_ground(msgs: &mut [MavMessage]) {
    for m in msgs.iter_mut() {
        match m {
            MavMessage::HEARTBEAT(h) => h
                .base_mode
                .remove(d::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
            MavMessage::VFR_HUD(v) => v.airspeed = 0.0,
            _ => {}
        }
    }
}

fn count(texts: &[String], what: &str) -> usize {
    texts.iter().filter(|t| t.contains(what)).count()
}

/// Sample time (s) of the first event whose text contains `what`.
fn event_at(s: &RunSummary, what: &str) -> Option<f64> {
    s.events
        .iter()
        .find(|e| e.text.contains(what))
        .and_then(|e| e.sample_t_s)
}

#[test]
fn disarmed_on_the_ground_a_hard_over_is_not_judged() {
    let c = CompanionUnderTest::start(Config::default(), OutputMode::Rates);
    let mut ap = FakeAutopilot::new(c.port);
    ap.fly(2.0, 1, |_, msgs, _| on_the_ground(msgs));
    hard_over(&mut ap);
    ap.fly(10.0, 1, |_, msgs, _| on_the_ground(msgs));
    ap.hear(0, std::time::Duration::from_millis(300));
    let s = c.stop();
    eprintln!(
        "disarmed, hard-over at 2 s: faults declared {}, final state {}, texts {:?}",
        s.counters.faults_declared, s.final_state, ap.heard.texts
    );
    assert_eq!(s.counters.faults_declared, 0, "{:?}", s.detections);
    assert!(s.detections.is_empty());
    assert_eq!(s.final_state, "Nominal");
    assert_eq!(
        count(&ap.heard.texts, "FTC: detector disarmed: disarmed"),
        1,
        "{:?}",
        ap.heard.texts
    );
    assert_eq!(count(&ap.heard.texts, "FTC: detector armed"), 0);
}

#[test]
fn armed_after_the_ground_phase_the_detector_arms_after_settling_and_detects() {
    let settle_s = Config::default().companion.phase_settle_s;
    let c = CompanionUnderTest::start(Config::default(), OutputMode::Rates);
    let mut ap = FakeAutopilot::new(c.port);
    ap.fly(2.0, 1, |_, msgs, _| on_the_ground(msgs));
    // "Take-off": armed and flying from 2 s; the detector arms 5 s later, judges 1 s after.
    let onset_s = 2.0 + settle_s + 3.0;
    ap.fly(onset_s, 1, |_, _, _| {});
    hard_over(&mut ap);
    ap.fly(onset_s + 4.0, 1, |_, _, _| {});
    ap.hear(0, std::time::Duration::from_millis(300));
    let s = c.stop();
    let armed_at = event_at(&s, "FTC: detector armed");
    eprintln!(
        "ground 0-2 s, flying after: detector armed at {armed_at:?} s (settle {settle_s} s), \
         hard-over at {onset_s:.2} s, detections {:?}",
        s.detections
    );
    assert_eq!(count(&ap.heard.texts, "FTC: detector disarmed"), 1);
    assert_eq!(count(&ap.heard.texts, "FTC: detector armed"), 1);
    let armed_at = armed_at.expect("detector armed");
    assert!(armed_at >= 2.0 + settle_s, "armed at {armed_at} s");
    let first = s.detections.first().expect("the hard-over is detected");
    assert!(first.sample_t_s >= onset_s, "{:?}", s.detections);
}

#[test]
fn started_in_flight_the_detector_arms_at_once_and_detects_as_before() {
    let c = CompanionUnderTest::start(Config::default(), OutputMode::Rates);
    let mut ap = FakeAutopilot::new(c.port);
    ap.fly(3.0, 1, |_, _, _| {});
    hard_over(&mut ap);
    ap.fly(7.0, 1, |_, _, _| {});
    ap.hear(0, std::time::Duration::from_millis(300));
    let s = c.stop();
    let armed_at = event_at(&s, "FTC: detector armed");
    eprintln!(
        "in-flight start: detector armed at {armed_at:?} s, hard-over at 3 s, detections {:?}",
        s.detections
    );
    assert!(armed_at.expect("detector armed") < 0.1);
    assert_eq!(count(&ap.heard.texts, "FTC: detector disarmed"), 0);
    let first = s.detections.first().expect("the hard-over is detected");
    assert!(first.sample_t_s >= 3.0, "{:?}", s.detections);
}
