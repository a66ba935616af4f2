//! The wire: golden frame bytes of our messages, round trips through the framer, and the
//! transports over real loopback sockets and a socat PTY pair.

mod common;

use common::{free_tcp_port, scratch_dir};
use mavftc::link::dialect::MavMessage;
use mavftc::link::frame::{encode, FrameParser};
use mavftc::link::mapping::{self, ActuatorHealth, FtcControl, FtcStatus, SensorHealth, TruthSlot};
use mavftc::link::transport::{Address, Link};
use mavftc::sitl::Vec3;
use mavlink_core::{MavHeader, Message};

fn samples() -> Vec<MavMessage> {
    vec![
        mapping::ftc_status(&FtcStatus {
            time_us: 123_456_789,
            fault_estimate_rad_s2: Vec3::new(0.5, -0.25, 1.0),
            residual_rad_s: Vec3::new(0.01, 0.02, -0.03),
            residual_norm: 0.0375,
            residual_threshold: 0.3,
            fault_flags: 1 | 4,
            state: 2,
            output_mode: 1,
            blamed_element: 4,
        }),
        mapping::actuator_health(&ActuatorHealth {
            time_us: 42,
            effectiveness: [1.0, 1.0, 0.5, 1.0, 1.0, f64::NAN, f64::NAN, f64::NAN],
            stuck_rad: [
                f64::NAN,
                f64::NAN,
                0.125,
                f64::NAN,
                f64::NAN,
                f64::NAN,
                f64::NAN,
                f64::NAN,
            ],
            health_flags: [0, 0, 35, 0, 0, 0, 0, 0],
            surface_count: 5,
        }),
        mapping::sensor_health(&SensorHealth {
            time_us: 7,
            gyro_bias_rad_s: Vec3::new(0.0, 0.1, 0.0),
            corrected_rates_rad_s: Vec3::new(0.5, 0.25, -0.5),
            flags: 2 | 64,
        }),
        mapping::ftc_control(&FtcControl {
            time_us: 9,
            reference_rates_rad_s: Vec3::new(0.1, 0.2, 0.3),
            setpoint_rates_rad_s: Vec3::new(0.15, 0.25, 0.35),
            fault_compensation_rad_s2: Vec3::new(-1.0, 0.0, 1.0),
            robust_term_rad_s2: Vec3::new(0.5, 0.5, 0.5),
        }),
        mapping::fault_truth(
            1_000_000,
            &[TruthSlot {
                unit: 0,
                index: 4,
                kind: 1,
                profile: 0,
                onset_s: 10.0,
                magnitude: 0.1,
            }],
        ),
    ]
}

fn frame(m: &MavMessage) -> Vec<u8> {
    let mut v = Vec::new();
    encode(
        MavHeader {
            system_id: 1,
            component_id: 191,
            sequence: 3,
        },
        m,
        &mut v,
    );
    v
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// Frame bytes of one message of each kind, pinned. CRC_EXTRA values agree with pymavlink's
/// generator (207, 246, 17, 23, 106); a change here is a wire break for every peer.
#[test]
fn golden_frames() {
    let extras: Vec<u8> = [43000u32, 43001, 43002, 43003, 43004]
        .iter()
        .map(|&id| MavMessage::extra_crc(id))
        .collect();
    assert_eq!(extras, vec![207, 246, 17, 23, 106]);
    let got: Vec<String> = samples().iter().map(|m| hex(&frame(m))).collect();
    let golden = include_str!("golden_frames.txt")
        .lines()
        .map(str::to_string)
        .collect::<Vec<_>>();
    if std::env::var("MAVFTC_BLESS").is_ok() {
        std::fs::write(
            concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden_frames.txt"),
            got.join("\n") + "\n",
        )
        .unwrap();
        return;
    }
    assert_eq!(got, golden);
}

#[test]
fn every_custom_message_round_trips() {
    let mut p = FrameParser::new();
    for m in samples() {
        p.push(&frame(&m));
        let (h, back, _) = p.next_frame().expect("frame decodes");
        assert_eq!((h.system_id, h.component_id, h.sequence), (1, 191, 3));
        // NaN != NaN: compare the re-encoded bytes instead of the values.
        assert_eq!(frame(&back), frame(&m));
    }
    assert_eq!(p.stats.frames_ok, 5);
}

async fn exchange(a: &str, b: &str) {
    let (aa, bb): (Address, Address) = (a.parse().unwrap(), b.parse().unwrap());
    let mut server = Link::open(&aa).await.unwrap();
    let mut client = Link::open(&bb).await.unwrap();
    let msgs = samples();
    let mut buf = vec![0u8; 4096];
    // Client speaks first (udpin/tcpin learn their peer from it).
    client.send(&frame(&msgs[0])).await.unwrap();
    let mut p = FrameParser::new();
    let mut got = 0;
    while got < 1 {
        let n = tokio::time::timeout(std::time::Duration::from_secs(5), server.recv(&mut buf))
            .await
            .expect("server receives")
            .unwrap();
        p.push(&buf[..n]);
        while p.next_frame().is_some() {
            got += 1;
        }
    }
    for m in &msgs {
        server.send(&frame(m)).await.unwrap();
    }
    let mut p = FrameParser::new();
    let mut got = 0;
    while got < msgs.len() {
        let n = tokio::time::timeout(std::time::Duration::from_secs(5), client.recv(&mut buf))
            .await
            .expect("client receives")
            .unwrap();
        p.push(&buf[..n]);
        while p.next_frame().is_some() {
            got += 1;
        }
    }
    assert_eq!(p.stats.crc_errors + p.stats.malformed, 0);
}

#[tokio::test]
async fn udp_loopback() {
    let port = free_tcp_port();
    exchange(
        &format!("udpin:127.0.0.1:{port}"),
        &format!("udpout:127.0.0.1:{port}"),
    )
    .await;
}

#[tokio::test]
async fn tcp_loopback() {
    let port = free_tcp_port();
    let a: Address = format!("tcpin:127.0.0.1:{port}").parse().unwrap();
    let mut server = Link::open(&a).await.unwrap();
    let task = tokio::spawn(async move {
        let mut buf = vec![0u8; 4096];
        let mut p = FrameParser::new();
        let n = server.recv(&mut buf).await.unwrap();
        p.push(&buf[..n]);
        assert!(p.next_frame().is_some());
        for m in samples() {
            server.send(&frame(&m)).await.unwrap();
        }
        server
    });
    let b: Address = format!("tcpout:127.0.0.1:{port}").parse().unwrap();
    let mut client = Link::open(&b).await.unwrap();
    client.send(&frame(&samples()[0])).await.unwrap();
    let mut buf = vec![0u8; 4096];
    let mut p = FrameParser::new();
    let mut got = 0;
    while got < 5 {
        let n = tokio::time::timeout(std::time::Duration::from_secs(5), client.recv(&mut buf))
            .await
            .unwrap()
            .unwrap();
        p.push(&buf[..n]);
        while p.next_frame().is_some() {
            got += 1;
        }
    }
    task.await.unwrap();
}

#[tokio::test]
async fn serial_over_socat_pty_pair() {
    let dir = scratch_dir("pty");
    let (pa, pb) = (dir.join("a"), dir.join("b"));
    let mut socat = match std::process::Command::new("socat")
        .arg("-d")
        .arg(format!("pty,raw,echo=0,link={}", pa.display()))
        .arg(format!("pty,raw,echo=0,link={}", pb.display()))
        .spawn()
    {
        Ok(c) => c,
        Err(e) => panic!("socat is required for the serial test (apt-get install socat): {e}"),
    };
    for _ in 0..100 {
        if pa.exists() && pb.exists() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    exchange(
        &format!("serial:{}:115200", pa.display()),
        &format!("serial:{}:115200", pb.display()),
    )
    .await;
    let _ = socat.kill();
    let _ = socat.wait();
}

/// The companion over real UDP with `companion.poll_window_us` set: every gyro datagram at
/// 1 kHz still gets its setpoint, reports still go out between them, the rate is learnt, and
/// the run ends promptly when asked to (the poll window blocks the runtime only briefly).
#[test]
fn companion_with_poll_window_answers_every_sample_and_stops_promptly() {
    use mavftc::config::Config;
    use mavftc::link::companion::OutputMode;
    use std::net::UdpSocket;
    use std::time::{Duration, Instant};
    let port = free_tcp_port();
    let mut cfg = Config::default();
    cfg.companion.poll_window_us = 200.0;
    let companion = common::fake_ap::CompanionUnderTest::start_at(
        format!("udpin:127.0.0.1:{port}"),
        port,
        cfg,
        OutputMode::Rates,
    );
    std::thread::sleep(Duration::from_millis(50));
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    let peer = format!("127.0.0.1:{port}");
    sock.set_read_timeout(Some(Duration::from_millis(1)))
        .unwrap();
    let hb = frame(&mapping::sitl_heartbeat(0, true));
    sock.send_to(&hb, &peer).unwrap();
    sock.send_to(
        &frame(&mapping::servo_output_raw(1_000, &[1500; 16])),
        &peer,
    )
    .unwrap();
    let (mut setpoints, mut statuses) = (0u64, 0u64);
    let mut parser = FrameParser::new();
    let mut buf = [0u8; 4096];
    // Count what comes back (setpoints, FTC_STATUS) until `until`.
    let mut read_until = |until: Instant, setpoints: &mut u64, statuses: &mut u64| loop {
        if let Ok(len) = sock.recv(&mut buf) {
            parser.push(&buf[..len]);
            while let Some((_, m, _)) = parser.next_frame() {
                match m {
                    MavMessage::SET_ATTITUDE_TARGET(_) => *setpoints += 1,
                    MavMessage::FTC_STATUS(_) => *statuses += 1,
                    _ => {}
                }
            }
        }
        if Instant::now() >= until {
            break;
        }
    };
    let n = 1000u64;
    let start = Instant::now();
    for k in 0..n {
        let due = start + Duration::from_micros(k * 1000);
        // Read what came back while waiting for the next sample's time.
        read_until(due, &mut setpoints, &mut statuses);
        let g = frame(&mapping::highres_imu(
            10_000 + k * 1000,
            &Vec3::new(0.01, 0.0, 0.0),
        ));
        sock.send_to(&g, &peer).unwrap();
    }
    read_until(
        Instant::now() + Duration::from_millis(300),
        &mut setpoints,
        &mut statuses,
    );
    let asked = Instant::now();
    let summary = companion.stop();
    let stop_s = asked.elapsed().as_secs_f64();
    assert_eq!(summary.counters.gyro_samples, n);
    assert_eq!(summary.counters.setpoints_sent, n);
    assert_eq!(setpoints, n, "every gyro sample answered over the socket");
    assert!(
        statuses >= 5,
        "reports go out between samples: {statuses} FTC_STATUS in 1.3 s"
    );
    assert_eq!(summary.reports_dropped, 0);
    assert!(stop_s < 0.5, "stopped {stop_s:.3} s after being asked");
}
