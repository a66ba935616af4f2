//! Source pinning and sample alignment over real loopback UDP: a scripted autopilot (the
//! SITL's MAVLink face stepped by the test, `common::fake_ap`) against the companion in rates
//! mode, with a spoofer's frames mixed in.
//!
//! - a foreign system's vehicle heartbeat first, then the real one: the real one is pinned,
//!   every IMU sample is answered and FTC_STATUS goes out; a later foreign heartbeat is
//!   counted and reported once;
//! - HIGHRES_IMU of the right system but component 99 (3 rad/s): ignored, counted, no fault;
//! - a stale SERVO_OUTPUT_RAW / ATTITUDE stream (frozen after 2 s): withheld, counted, no
//!   false fault (and, as a control, the same flight with the age limit lifted does declare
//!   one).

mod common;

use common::fake_ap::{CompanionUnderTest, FakeAutopilot};
use mavftc::config::Config;
use mavftc::link::companion::OutputMode;
use mavftc::link::dialect::MavMessage;
use mavftc::link::mapping;
use mavftc::sitl::Vec3;

fn sitl_heartbeat() -> MavMessage {
    mapping::sitl_heartbeat(0, true)
}

#[test]
fn a_foreign_first_heartbeat_changes_nothing() {
    let c = CompanionUnderTest::start(Config::default(), OutputMode::Rates);
    let mut ap = FakeAutopilot::new(c.port);
    ap.send(2, 1, &[sitl_heartbeat()]);
    std::thread::sleep(std::time::Duration::from_millis(20));
    ap.send(1, 1, &[sitl_heartbeat()]);
    // Two IMU samples to a datagram: every setpoint is in the latency histogram.
    let mut foreign_sent = 0;
    let sent = ap.fly(4.0, 2, |t, _, extra| {
        if (1.0..1.5).contains(&t) || (3.0..3.1).contains(&t) {
            extra.push((2, 1, sitl_heartbeat()));
            foreign_sent += 1;
        }
    });
    ap.hear(0, std::time::Duration::from_millis(300));
    let s = c.stop();
    let k = &s.counters;
    eprintln!(
        "foreign first heartbeat: {sent} IMU sent, {} setpoints heard, {} FTC_STATUS, autopilot {:?}, foreign heartbeats {} of {foreign_sent}, latency entries {} of {} setpoints",
        ap.heard.setpoints, ap.heard.ftc_status, s.autopilot, k.foreign_heartbeats,
        s.setpoint_latency.count, k.setpoints_sent
    );
    assert_eq!(s.autopilot.as_deref(), Some("MavftcSitl sys 1 comp 1"));
    assert_eq!(ap.heard.setpoints, sent, "every IMU sample answered");
    assert!(ap.heard.ftc_status >= 1);
    assert_eq!(k.foreign_heartbeats, foreign_sent);
    let reports = ap
        .heard
        .texts
        .iter()
        .filter(|t| t.contains("ignoring vehicle sys 2 comp 1"))
        .count();
    assert_eq!(reports, 1, "{:?}", ap.heard.texts);
    assert!(ap
        .heard
        .texts
        .iter()
        .any(|t| t.contains("found mavftc SITL (sys 1 comp 1)")));
    assert_eq!(s.setpoint_latency.count, k.setpoints_sent);
    assert_eq!(s.setpoint_ready_latency.count, k.setpoints_sent);
    assert_eq!(k.faults_declared, 0);
}

#[test]
fn another_components_gyro_is_ignored_and_counted() {
    let c = CompanionUnderTest::start(Config::default(), OutputMode::Rates);
    let mut ap = FakeAutopilot::new(c.port);
    ap.send(1, 1, &[sitl_heartbeat()]);
    let mut spoofed = 0u64;
    let sent = ap.fly(6.0, 1, |t, _, extra| {
        let t_us = (t * 1e6).round() as u64;
        let m = mapping::highres_imu(t_us + 1, &Vec3::new(3.0, 3.0, 3.0));
        extra.push((1, 99, m));
        spoofed += 1;
    });
    let s = c.stop();
    let k = &s.counters;
    eprintln!(
        "foreign component: {sent} IMU sent, {spoofed} spoofed, wrong component {}, gyro samples {}, faults {}",
        k.wrong_component, k.gyro_samples, k.faults_declared
    );
    assert_eq!(ap.heard.setpoints, sent);
    assert_eq!(k.wrong_component, spoofed);
    assert_eq!(k.wrong_system, 0);
    assert_eq!(k.faults_declared, 0, "{:?}", s.detections);
    assert!(s.detections.is_empty());
}

/// Fly 8 s with SERVO_OUTPUT_RAW and ATTITUDE frozen (last message before 2 s repeated);
/// (summary, IMU samples sent).
fn frozen_streams(cfg: Config) -> (mavftc::link::run::RunSummary, u64) {
    let c = CompanionUnderTest::start(cfg, OutputMode::Rates);
    let mut ap = FakeAutopilot::new(c.port);
    ap.send(1, 1, &[sitl_heartbeat()]);
    let (mut servo, mut att) = (None, None);
    let sent = ap.fly(8.0, 1, |t, msgs, _| {
        for m in msgs.iter_mut() {
            match m {
                MavMessage::SERVO_OUTPUT_RAW(_) if t >= 2.0 => *m = servo.clone().unwrap(),
                MavMessage::ATTITUDE(_) if t >= 2.0 => *m = att.clone().unwrap(),
                MavMessage::SERVO_OUTPUT_RAW(_) => servo = Some(m.clone()),
                MavMessage::ATTITUDE(_) => att = Some(m.clone()),
                _ => {}
            }
        }
    });
    (c.stop(), sent)
}

#[test]
fn a_stale_servo_and_attitude_stream_raises_no_false_fault() {
    let (s, sent) = frozen_streams(Config::default());
    let k = &s.counters;
    eprintln!(
        "frozen servo/attitude: {sent} IMU sent, stale servo {}, stale attitude {}, faults {}",
        k.stale_servo, k.stale_attitude, k.faults_declared
    );
    assert!(k.stale_servo > 1000, "{k:?}");
    assert!(k.stale_attitude > 1000, "{k:?}");
    assert_eq!(k.faults_declared, 0, "{:?}", s.detections);
    let mut lifted = Config::default();
    lifted.companion.max_sample_age_s = 10.0;
    let (s, _) = frozen_streams(lifted);
    eprintln!(
        "control, age limit lifted to 10 s: faults declared {} ({:?})",
        s.counters.faults_declared,
        s.detections.iter().map(|d| &d.blamed).collect::<Vec<_>>()
    );
    assert!(
        s.counters.faults_declared > 0,
        "the frozen streams are a real test: without the limit they fool the diagnoser"
    );
}
