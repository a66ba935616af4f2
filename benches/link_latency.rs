//! Companion latency over loopback UDP (plain harness; prints its numbers):
//! `cargo bench --bench link_latency` (env MAVFTC_LAT_SECONDS, default 60).
//!
//! This process plays the autopilot on a std UDP socket: HEARTBEAT, SERVO_OUTPUT_RAW at
//! 50 Hz and HIGHRES_IMU at 1 kHz (spin-paced), to `mavftc`'s companion loop (`rates` mode)
//! running on its own thread. For every gyro sample the companion sends one
//! SET_ATTITUDE_TARGET; the time from our send to our receipt of it is the round trip.
//! The same is measured against a bare UDP echo thread (baseline); the companion's added
//! latency is reported as the difference of the percentiles. Then the input rate is raised
//! (2 s per step) to find the highest rate with no setpoint missing.

use mavftc::config::Config;
use mavftc::link::companion::OutputMode;
use mavftc::link::dialect::MavMessage;
use mavftc::link::frame::{encode, FrameParser};
use mavftc::link::mapping;
use mavftc::sitl::{Airframe, Vec3};
use mavlink_core::MavHeader;
use std::net::UdpSocket;
use std::time::{Duration, Instant};

fn frame(m: &MavMessage, seq: u8) -> Vec<u8> {
    let mut v = Vec::new();
    encode(
        MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: seq,
        },
        m,
        &mut v,
    );
    v
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    if v.is_empty() {
        return f64::NAN;
    }
    v[((v.len() as f64 - 1.0) * p).round() as usize]
}

/// Send gyro at `rate_hz` for `secs` to `peer`; return (latencies µs, sent, received).
fn drive(
    sock: &UdpSocket,
    peer: &str,
    rate_hz: f64,
    secs: f64,
    echo: bool,
) -> (Vec<f64>, u64, u64) {
    // Drain what a previous run left in the socket.
    sock.set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let mut junk = [0u8; 4096];
    while sock.recv(&mut junk).is_ok() {}
    sock.set_read_timeout(Some(Duration::from_micros(50)))
        .unwrap();
    let hb = frame(&mapping::sitl_heartbeat(0, true), 0);
    let mut parser = FrameParser::new();
    let mut buf = [0u8; 4096];
    let n = (rate_hz * secs) as u64;
    let mut sent_at = Vec::with_capacity(n as usize);
    let mut lat = Vec::with_capacity(n as usize);
    let mut received = 0u64;
    let period = Duration::from_secs_f64(1.0 / rate_hz);
    let t0 = Instant::now();
    // Timestamps keep increasing across calls (the companion drops samples older than the last).
    let base_us = 1_000_000 + epoch().elapsed().as_micros() as u64;
    let mut next = t0;
    let mut k = 0u64;
    let mut recv_some = |sent_at: &Vec<Instant>, lat: &mut Vec<f64>, received: &mut u64| {
        while let Ok(len) = sock.recv(&mut buf) {
            if echo {
                if let Some(t) = sent_at.get(*received as usize) {
                    lat.push(t.elapsed().as_secs_f64() * 1e6);
                }
                *received += 1;
                continue;
            }
            parser.push(&buf[..len]);
            while let Some((_, m, _)) = parser.next_frame() {
                if let MavMessage::SET_ATTITUDE_TARGET(_) = m {
                    if let Some(t) = sent_at.get(*received as usize) {
                        lat.push(t.elapsed().as_secs_f64() * 1e6);
                    }
                    *received += 1;
                }
            }
        }
    };
    while k < n {
        let now = Instant::now();
        if now >= next {
            if !echo && k % (rate_hz as u64).max(1) == 0 {
                let _ = sock.send_to(&hb, peer);
            }
            if !echo && k % ((rate_hz / 50.0) as u64).max(1) == 0 {
                let _ = sock.send_to(
                    &frame(
                        &mapping::servo_output_raw(base_us + k * 1000, &[1500; 16]),
                        1,
                    ),
                    peer,
                );
            }
            let g = frame(
                &mapping::highres_imu(
                    base_us + (k as f64 * 1e6 / rate_hz) as u64,
                    &Vec3::new(0.01, 0.0, 0.0),
                ),
                k as u8,
            );
            sent_at.push(Instant::now());
            let _ = sock.send_to(&g, peer);
            k += 1;
            next += period;
        }
        recv_some(&sent_at, &mut lat, &mut received);
    }
    let end = Instant::now() + Duration::from_millis(300);
    while Instant::now() < end {
        recv_some(&sent_at, &mut lat, &mut received);
    }
    (lat, n, received)
}

fn epoch() -> Instant {
    static E: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
    *E.get_or_init(Instant::now)
}

fn start_companion(port: u16) {
    std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        let addr = format!("udpin:127.0.0.1:{port}").parse().unwrap();
        let _ = rt.block_on(mavftc::link::run::run_companion(
            &addr,
            Airframe::cao2019(),
            &Config::default(),
            OutputMode::Rates,
            None,
            std::future::pending(),
        ));
    });
    std::thread::sleep(Duration::from_millis(200));
}

fn main() {
    let secs: f64 = std::env::var("MAVFTC_LAT_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60.0);
    // Baseline: UDP echo.
    let echo = UdpSocket::bind("127.0.0.1:0").unwrap();
    let echo_addr = echo.local_addr().unwrap().to_string();
    std::thread::spawn(move || {
        let mut b = [0u8; 4096];
        while let Ok((n, from)) = echo.recv_from(&mut b) {
            let _ = echo.send_to(&b[..n], from);
        }
    });
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    let (mut base, _, _) = drive(&sock, &echo_addr, 1000.0, secs.min(10.0), true);
    let (b50, b99) = (percentile(&mut base, 0.5), percentile(&mut base, 0.99));
    println!("UDP echo baseline round trip:       p50 {b50:7.1} µs  p99 {b99:7.1} µs");

    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    start_companion(port);
    let peer = format!("127.0.0.1:{port}");
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    // Warm-up: heartbeat and a second of data.
    let _ = drive(&sock, &peer, 1000.0, 1.0, false);
    let (mut lat, sent, got) = drive(&sock, &peer, 1000.0, secs, false);
    let (p50, p99, max) = (
        percentile(&mut lat, 0.5),
        percentile(&mut lat, 0.99),
        percentile(&mut lat, 1.0),
    );
    println!("gyro → setpoint round trip, 1 kHz for {secs:.0} s: p50 {p50:7.1} µs  p99 {p99:7.1} µs  max {max:7.1} µs; sent {sent}, setpoints {got}, missing {}", sent.saturating_sub(got));
    println!("added by the companion (round trip − echo baseline): p50 {:7.1} µs  p99 {:7.1} µs  (target p99 ≤ 50 µs)", p50 - b50, p99 - b99);
    let mut best = 0.0;
    for rate in [2000.0, 5000.0, 10_000.0, 20_000.0, 40_000.0] {
        let port = std::net::UdpSocket::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        start_companion(port);
        let peer = format!("127.0.0.1:{port}");
        let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
        let _ = drive(&sock, &peer, 1000.0, 0.5, false);
        let (_, sent, got) = drive(&sock, &peer, rate, 2.0, false);
        println!(
            "input {rate:6.0} Hz for 2 s: sent {sent}, setpoints {got}, missing {}",
            sent.saturating_sub(got)
        );
        if got >= sent {
            best = rate;
        } else {
            break;
        }
    }
    println!(
        "highest input rate sustained without a missing setpoint: {best:.0} Hz (target ≥ 5000 Hz)"
    );
}
