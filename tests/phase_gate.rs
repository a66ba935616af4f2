//! The flight-phase gate end to end over loopback UDP: the built-in SITL's face (the fake
//! autopilot of `common::fake_ap`) flies, its HEARTBEAT and VFR_HUD rewritten by this test to
//! say "disarmed, on the ground, 0 m/s" where a case needs it, with an aileron hard-over
//! injected in the SITL; the companion (`mavftc run` logic, rates mode, default settings).
//!
//! - disarmed on the ground: no judgement, no declaration, "FTC: detector disarmed" said once;
//! - armed after the ground phase: the detector arms `phase_settle_s` later ("FTC: detector
//!   armed" once) and the hard-over injected after that is detected;
//! - a companion started with the vehicle already flying arms at once and detects as before;
//! - after take-off and settling, a hard-over is declared as quickly as after an in-flight
//!   start, blamed on the same surface: estimator and diagnoser converged while settling.
//!
//! The companion uses the airframe's channel map (`companion.channel_map = "airframe"`, the
//! map the fake autopilot would answer): the parameter exchange runs on local time, which a
//! simulated flight outruns, and these cases are about the gate, not the map.

mod common;

use common::fake_ap::{CompanionUnderTest, FakeAutopilot};
use mavftc::config::Config;
use mavftc::link::companion::params::ChannelMapSource;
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

/// Default settings with the airframe's channel map (see the module doc).
fn config() -> Config {
    let mut cfg = Config::default();
    cfg.companion.channel_map = ChannelMapSource::Airframe;
    cfg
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
    let c = CompanionUnderTest::start(config(), OutputMode::Rates);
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
    let c = CompanionUnderTest::start(config(), OutputMode::Rates);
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
    let c = CompanionUnderTest::start(config(), OutputMode::Rates);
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

/// The SITL face's HEARTBEAT period (s).
const HEARTBEAT_PERIOD_S: f64 = 1.0;

/// Fly `ground_s` on the ground (0 = started in flight), then flying, a hard-over
/// `after_arm_s` after the detector can judge; the first declaration's delay from the onset
/// (s) and the blame it settled on.
fn detection_delay(ground_s: f64, after_arm_s: f64) -> (f64, String) {
    let cfg = config();
    // Judging starts when the gate opens after a take-off (its settle time, longer than the
    // start-up below), or after the companion's warm-up and the diagnoser's arming when it
    // starts in flight.
    let start_up_s = cfg.companion.warmup_s + cfg.diagnosis.arm_s;
    let judging_s = if ground_s > 0.0 {
        // The gate's conditions come true at the first armed HEARTBEAT (1 Hz) after the
        // ground phase.
        ground_s + HEARTBEAT_PERIOD_S + cfg.companion.phase_settle_s.max(start_up_s)
    } else {
        start_up_s
    };
    let onset_s = judging_s + after_arm_s;
    let c = CompanionUnderTest::start(cfg, OutputMode::Rates);
    let mut ap = FakeAutopilot::new(c.port);
    if ground_s > 0.0 {
        ap.fly(ground_s, 1, |_, msgs, _| on_the_ground(msgs));
    }
    ap.fly(onset_s, 1, |_, _, _| {});
    hard_over(&mut ap);
    ap.fly(onset_s + 2.0, 1, |_, _, _| {});
    ap.hear(0, std::time::Duration::from_millis(300));
    let s = c.stop();
    let armed_at = event_at(&s, "FTC: detector armed").expect("detector armed");
    assert!(
        armed_at < onset_s,
        "armed at {armed_at} s, after the onset {onset_s} s"
    );
    let first = s
        .detections
        .iter()
        .find(|d| d.sample_t_s >= onset_s)
        .unwrap_or_else(|| panic!("no declaration after {onset_s} s: {:?}", s.detections));
    assert!(
        s.detections.iter().all(|d| d.sample_t_s >= onset_s),
        "false alarm before the onset at {onset_s} s: {:?}",
        s.detections
    );
    // The settled blame: the last change of the blamed element after the declaration (the
    // isolation settles within `isolation_settle_s`; the twin aileron may be blamed first).
    let settled = s
        .events
        .iter()
        .filter(|e| e.text.starts_with("blamed: "))
        .filter(|e| e.sample_t_s.is_some_and(|t| t >= first.sample_t_s))
        .last()
        .map_or(first.blamed.clone(), |e| {
            e.text["blamed: ".len()..].to_string()
        });
    eprintln!(
        "onset {onset_s:.3} s: declared {:?}, settled blame {settled}",
        first
    );
    (first.sample_t_s - onset_s, settled)
}

#[test]
fn after_take_off_and_settling_a_hard_over_is_declared_as_fast_as_in_flight() {
    let cfg = config();
    // The blame: the settled one (see `detection_delay`). The bound: the debounce (`hold_s`) after the residual crosses its threshold, plus a
    // few samples of the residual's rise through the actuator lag and the observer (the
    // SITL's IMU at 250 Hz: 4 ms a sample), with the same margin either way.
    let sample_s = 0.004;
    let bound_s = cfg.diagnosis.hold_s + 25.0 * sample_s;
    let (in_flight_s, in_flight_blamed) = detection_delay(0.0, 0.5);
    let (take_off_s, take_off_blamed) = detection_delay(2.0, 0.5);
    eprintln!(
        "hard-over 0.5 s after judging starts: declared {:.0} ms after onset in flight \
         ({in_flight_blamed}), {:.0} ms after take-off + settle ({take_off_blamed}); bound \
         {:.0} ms",
        in_flight_s * 1e3,
        take_off_s * 1e3,
        bound_s * 1e3
    );
    assert!(in_flight_s <= bound_s, "in flight: {in_flight_s} s");
    assert!(take_off_s <= bound_s, "after take-off: {take_off_s} s");
    assert!(
        in_flight_blamed.ends_with("aileron_left"),
        "{in_flight_blamed}"
    );
    assert!(
        take_off_blamed.ends_with("aileron_left"),
        "{take_off_blamed}"
    );
}

/// The SITL's telemetry with the airspeed below `min_airspeed_m_s` (armed, flying).
fn slow(msgs: &mut [MavMessage]) {
    for m in msgs.iter_mut() {
        if let MavMessage::VFR_HUD(v) = m {
            v.airspeed = 3.0;
        }
    }
}

#[test]
fn a_fault_is_held_while_the_gate_closes_in_flight_and_reset_when_the_flight_is_over() {
    // Flying, a hard-over declared; then the airspeed dips (armed: an upset): the fault is
    // held, not reported NOMINAL; then "landed" (disarmed, 0 m/s): the supervisor goes back to
    // NOMINAL, heard as a transition and logged as one in the summary.
    let c = CompanionUnderTest::start(config(), OutputMode::Rates);
    let mut ap = FakeAutopilot::new(c.port);
    ap.fly(3.0, 1, |_, _, _| {});
    hard_over(&mut ap);
    ap.fly(6.0, 1, |_, _, _| {});
    ap.fly(7.0, 1, |_, msgs, _| slow(msgs));
    ap.fly(9.0, 1, |_, msgs, _| on_the_ground(msgs));
    ap.hear(0, std::time::Duration::from_millis(300));
    let s = c.stop();
    eprintln!(
        "transitions {:?}\ntexts {:?}",
        s.transitions, ap.heard.texts
    );
    assert!(!s.detections.is_empty(), "the hard-over is declared first");
    assert_eq!(
        count(&ap.heard.texts, "FTC: detector disarmed: airspeed"),
        1
    );
    assert_eq!(count(&ap.heard.texts, "FTC: fault held"), 1);
    let held = event_at(&s, "FTC: fault held").expect("held");
    let last = s.transitions.last().expect("transitions");
    assert_eq!(last.to, "Nominal", "{:?}", s.transitions);
    assert_ne!(last.from, "Nominal");
    assert!(last.text.ends_with("->Nominal: flight over"), "{last:?}");
    assert!(
        last.sample_t_s >= 7.0 && held < 7.0,
        "held at {held}, reset at {last:?}"
    );
    assert_eq!(count(&ap.heard.texts, "->Nominal: flight over"), 1);
    assert_eq!(s.final_state, "Nominal");
}
