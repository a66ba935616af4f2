//! The vehicle's own channel map over real loopback UDP: the built-in SITL's MAVLink face
//! (`common::fake_ap`, answering PARAM_REQUEST_READ from its SERVOn_* table) against the
//! companion in rates mode with default settings.
//!
//! - the map is read from the SITL's parameters, equals its airframe's, and is reported once
//!   (event log and STATUSTEXT pieces starting "FTC: channels");
//! - a SITL that never answers parameters: after `companion.param_timeout_s` the airframe's
//!   own servo entries are used, said exactly once.

mod common;

use common::fake_ap::{CompanionUnderTest, FakeAutopilot};
use mavftc::config::Config;
use mavftc::link::companion::OutputMode;
use mavftc::link::mapping;
use std::time::Duration;

/// Fly `sim_s` of simulated time, listen (answering parameter requests) for `pause_s` of wall
/// time (the exchange's retries and timeout run on local time), fly 1 s more.
fn fly(cfg: Config, answer_params: bool, sim_s: f64, pause_s: f64) -> (Vec<String>, Vec<String>) {
    let c = CompanionUnderTest::start(cfg, OutputMode::Rates);
    let mut ap = FakeAutopilot::new(c.port);
    ap.answer_params = answer_params;
    ap.send(1, 1, &[mapping::sitl_heartbeat(0, true)]);
    let mut sent = ap.fly(sim_s, 1, |_, _, _| {});
    ap.hear(1, Duration::from_secs_f64(pause_s));
    sent += ap.fly(sim_s + 1.0, 1, |_, _, _| {});
    ap.hear(0, Duration::from_millis(300));
    let s = c.stop();
    let events: Vec<String> = s.events.iter().map(|e| e.text.clone()).collect();
    eprintln!(
        "{sent} IMU sent, {} setpoints heard; channel texts: {:?}",
        ap.heard.setpoints,
        ap.heard
            .texts
            .iter()
            .filter(|t| t.contains("FTC:") || t.contains("channel"))
            .collect::<Vec<_>>()
    );
    (ap.heard.texts.clone(), events)
}

#[test]
fn the_sitls_map_is_read_and_reported_once() {
    let (texts, events) = fly(Config::default(), true, 2.0, 3.0);
    let first: Vec<&String> = texts
        .iter()
        .filter(|t| t.starts_with("FTC: channels"))
        .collect();
    assert_eq!(first.len(), 1, "{texts:?}");
    let joined = events
        .iter()
        .skip_while(|e| !e.starts_with("FTC: channels"))
        .take(3)
        .cloned()
        .collect::<Vec<_>>()
        .join(" ");
    assert!(
        joined.contains(
            "aileron_left=1 aileron_right=2 elevator_left=3 elevator_right=4 rudder=5 (from autopilot)"
        ),
        "{events:?}"
    );
    assert!(!texts.iter().any(|t| t.contains("did not answer")));
}

#[test]
fn a_silent_autopilot_falls_back_to_the_airframe_once() {
    let mut cfg = Config::default();
    cfg.companion.param_timeout_s = 1.0;
    let (texts, events) = fly(cfg, false, 2.0, 1.5);
    let said = texts
        .iter()
        .filter(|t| t.contains("did not answer"))
        .count();
    assert_eq!(said, 1, "{texts:?}");
    assert_eq!(
        events
            .iter()
            .filter(|e| e.contains("did not answer"))
            .count(),
        1,
        "{events:?}"
    );
    assert!(!texts.iter().any(|t| t.starts_with("FTC: channels")));
}
