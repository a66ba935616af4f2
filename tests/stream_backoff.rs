//! Streams that fit the autopilot, and STATUSTEXT that does not flood, over real loopback UDP
//! against the scripted autopilot (`common::fake_ap`) with the companion in rates mode.
//!
//! - an autopilot that refuses SET_MESSAGE_INTERVAL below 25 ms (ArduPlane at its default
//!   50 Hz loop: DENIED plus its "too fast" STATUSTEXT) and streams at what it granted,
//!   starting at a low default rate: the companion, asking 250 Hz, settles at 40 Hz — the
//!   largest accepted rate, reached by halving to 31.25 Hz and then bisecting in whole ms —
//!   says so in exactly one STATUSTEXT, and runs there (every sample admitted and answered,
//!   reports going out);
//! - a link that drops out every ~0.3 s (wall clock) for longer than the staleness timeout:
//!   the first loss and its recovery are said, the rest summarised once per window, so the
//!   number of telemetry STATUSTEXTs is bounded by the window, not by the losses.

mod common;

use common::fake_ap::{CompanionUnderTest, FakeAutopilot, IntervalLimit};
use mavftc::config::Config;
use mavftc::link::companion::ingest::streams;
use mavftc::link::companion::OutputMode;
use mavftc::link::mapping;
use mavftc::link::sitl_face::SitlOptions;
use std::time::{Duration, Instant};

fn config(sets: &[&str]) -> Config {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Config::load(None, &sets).unwrap()
}

#[test]
fn a_refused_rate_backs_off_to_the_largest_granted_and_runs_there() {
    // The status set is paced by the companion's local clock, the span by lockstep round
    // trips: 400 of them can take < 0.1 s of wall time on a fast machine, so the reports run
    // at the largest rate allowed (100 Hz) for the span to hold some whatever the machine.
    let c = CompanionUnderTest::start(config(&["companion.status_rate_hz=100"]), OutputMode::Rates);
    // ArduPilot's default streams are slow: the fake starts at 4 Hz until asked.
    let opts = SitlOptions {
        stream_rate_hz: 4.0,
        ..SitlOptions::default()
    };
    let mut ap = FakeAutopilot::with_options(c.port, opts);
    ap.interval_limit = Some(IntervalLimit {
        min_interval_us: 25_000.0,
    });
    ap.send(1, 1, &[mapping::sitl_heartbeat(0, true)]);
    let wall = Instant::now();
    let said = |ap: &FakeAutopilot| ap.heard.texts.iter().any(|t| t.contains("streams "));
    while !said(&ap) && wall.elapsed() < Duration::from_secs(30) {
        let t = ap.ap.t_s();
        ap.fly(t + 0.5, 1, |_, _, _| {});
    }
    let settled_wall_s = wall.elapsed().as_secs_f64();
    let t0 = ap.ap.t_s();
    let (setpoints0, status0) = (ap.heard.setpoints, ap.heard.ftc_status);
    let span_wall = Instant::now();
    let sent = ap.fly(t0 + 10.0, 1, |_, _, _| {});
    let span_wall_s = span_wall.elapsed().as_secs_f64();
    let span_setpoints = ap.heard.setpoints - setpoints0;
    // 400 lockstep round trips can take only ~25 ms of wall time: the span's reports are
    // those heard by 15 ms (1.5 report periods at 100 Hz) after its last setpoint.
    ap.listen_for(Duration::from_millis(15));
    let span_status = ap.heard.ftc_status - status0;
    let s = c.stop();
    let k = &s.counters;
    let texts: Vec<&String> = ap
        .heard
        .texts
        .iter()
        .filter(|t| t.contains("streams "))
        .collect();
    eprintln!("requests answered by the fake (id, interval µs, accepted):");
    for r in &ap.intervals.requests {
        eprintln!("  {r:?}");
    }
    eprintln!(
        "settled after {settled_wall_s:.2} s wall; then {sent} IMU samples in 10 s simulated \
         ({span_wall_s:.3} s wall, {span_status} FTC_STATUS); \
         companion: gyro samples {}, stream intervals fast {} µs slow {} µs, granted {} given up {}, \
         acks accepted {} refused {}, FTC_STATUS heard {}, stale servo {}, faults declared {}",
        k.gyro_samples,
        k.stream_fast_interval_us,
        k.stream_slow_interval_us,
        k.streams_granted,
        k.streams_given_up,
        k.interval_acks_accepted,
        k.interval_acks_refused,
        ap.heard.ftc_status,
        k.stale_servo,
        k.faults_declared
    );
    eprintln!("STATUSTEXT heard: {:?}", ap.heard.texts);

    // 40 Hz, not the 31.25 Hz of pure halving; said once.
    assert_eq!(k.stream_fast_interval_us, 25_000, "{k:?}");
    assert_eq!(texts.len(), 1, "{:?}", ap.heard.texts);
    assert!(
        texts[0].starts_with("mavftc: streams 40 Hz (250 refused)"),
        "{}",
        texts[0]
    );
    // The leader's search: 250, 125, 62.5 refused, 31.25 granted, then bisected to 25 ms.
    let lead: Vec<(f64, bool)> = ap
        .intervals
        .requests
        .iter()
        .filter(|r| r.0 == mapping::ids::HIGHRES_IMU)
        .map(|r| (r.1, r.2))
        .collect();
    assert_eq!(
        lead,
        [
            (4_000.0, false),
            (8_000.0, false),
            (16_000.0, false),
            (32_000.0, true),
            (24_000.0, false),
            (28_000.0, true),
            (26_000.0, true),
            (25_000.0, true)
        ]
    );
    // The core streams granted; the messages this SITL does not stream are given up quietly.
    assert!(k.streams_granted >= 4, "{k:?}");
    let requested = (streams::FAST.len() + streams::SLOW.len()) as u64;
    assert_eq!(k.streams_granted + k.streams_given_up, requested, "{k:?}");
    // It runs at the granted rate: every sample admitted and answered, reports going out.
    // (Before it settles the streams run at mixed rates: servo outputs and attitude may be
    // withheld as too old, and the 4 Hz start-up gaps reset the estimators; counted.)
    assert!((395..=405).contains(&sent), "{sent}");
    assert_eq!(
        span_setpoints, sent,
        "every sample of the 40 Hz span answered"
    );
    assert_eq!(ap.heard.setpoints, k.gyro_samples, "{k:?}");
    assert!(span_status > 0, "reports during the 40 Hz span");
}

#[test]
fn a_flapping_link_gives_a_bounded_number_of_statustexts() {
    const WINDOW_S: f64 = 2.0;
    let c = CompanionUnderTest::start(
        config(&["companion.statustext_window_s=2.0"]),
        OutputMode::Rates,
    );
    let mut ap = FakeAutopilot::new(c.port);
    ap.send(1, 1, &[mapping::sitl_heartbeat(0, true)]);
    // 0.3 s of simulated flight, then 0.3 s of silence (> the 0.2 s staleness timeout).
    let wall = Instant::now();
    let mut next_cut = 0.3;
    let mut cuts = 0u64;
    ap.fly(8.0, 2, |t, _, _| {
        if t >= next_cut {
            next_cut += 0.3;
            cuts += 1;
            std::thread::sleep(Duration::from_millis(300));
        }
    });
    ap.hear(0, Duration::from_millis(300));
    let wall_s = wall.elapsed().as_secs_f64();
    let s = c.stop();
    let k = &s.counters;
    let telemetry: Vec<&String> = ap
        .heard
        .texts
        .iter()
        .filter(|t| t.contains("telemetry"))
        .collect();
    eprintln!(
        "{cuts} cuts in {wall_s:.1} s wall: telemetry losses {}, STATUSTEXT sent {} (held back {}), \
         telemetry STATUSTEXT heard {}:",
        k.telemetry_losses,
        k.statustext_sent,
        k.statustext_suppressed,
        telemetry.len()
    );
    for t in &telemetry {
        eprintln!("  {t}");
    }
    assert!(k.telemetry_losses >= 10, "{k:?}");
    // The first loss and its recovery, then at most one summary per window.
    assert!(telemetry[0].contains("telemetry lost"), "{telemetry:?}");
    assert!(telemetry[1].contains("telemetry back"), "{telemetry:?}");
    let bound = 2 + (wall_s / WINDOW_S).ceil() as usize + 1;
    assert!(
        telemetry.len() <= bound,
        "{} > {bound}: {telemetry:?}",
        telemetry.len()
    );
    assert!(
        telemetry
            .iter()
            .any(|t| t.contains("telemetry lost") && t.contains("x in ")),
        "a summary: {telemetry:?}"
    );
    assert!(k.statustext_suppressed >= k.telemetry_losses, "{k:?}");
}
