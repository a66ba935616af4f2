//! MAVLink 2 signing over real loopback UDP.
//!
//! - SITL (`run_sitl_signed`) and companion (`companion.signing_key_file`) keyed alike, in
//!   lockstep: every frame each way is signed and verified, none refused, and the flight is
//!   the same as the unsigned one (same setpoints, same tracking error: signing changes
//!   nothing but the bytes);
//! - a companion requiring signing, fed by a scripted autopilot (`common::fake_ap`): unsigned
//!   frames and frames signed with another key are refused, counted and change nothing (no
//!   setpoint, no gyro sample, no autopilot pinned); then correctly signed ones are all
//!   answered, with replies that verify with the key; RADIO_STATUS passes unsigned.

mod common;

use common::fake_ap::{CompanionUnderTest, FakeAutopilot};
use mavftc::config::{Config, FilePath};
use mavftc::link::companion::OutputMode;
use mavftc::link::dialect::{MavMessage, RADIO_STATUS_DATA};
use mavftc::link::frame::FrameParser;
use mavftc::link::mapping;
use mavftc::link::run::{wall_timestamp, SigningOptions, SitlSummary};
use mavftc::link::signing::{Signer, SigningKey, Verifier};
use mavftc::link::sitl_face::SitlOptions;
use mavftc::link::transport::Address;
use mavftc::sitl::Airframe;
use std::time::Duration;

const KEY: [u8; 32] = *b"mavftc-signing-wire-test-key-32b";

fn key_file(tag: &str, key: &[u8]) -> std::path::PathBuf {
    let f = common::scratch_dir("signing-wire").join(format!("{tag}.key"));
    std::fs::write(&f, key).unwrap();
    f
}

fn keyed(cfg: &mut Config, tag: &str, require: bool) {
    cfg.companion.signing_key_file = FilePath(key_file(tag, &KEY).display().to_string());
    cfg.companion.require_signing = require;
}

/// A lockstep flight of `sim_s` with SITL and companion in-process; both keyed when `signed`.
fn lockstep(sim_s: f64, signed: bool) -> (SitlSummary, mavftc::link::run::RunSummary) {
    let port = common::free_udp_port();
    let mut cfg = Config::default();
    if signed {
        keyed(&mut cfg, "lockstep", true);
    }
    let comp = common::fake_ap::CompanionUnderTest::start_at(
        format!("udpout:127.0.0.1:{port}"),
        port,
        cfg,
        OutputMode::Rates,
    );
    let signing = signed.then(|| SigningOptions {
        key: SigningKey::from_bytes(KEY),
        link_id: 7,
        require: true,
    });
    let addr: Address = format!("udpin:127.0.0.1:{port}").parse().unwrap();
    let (sitl, _) = common::runtime()
        .block_on(mavftc::link::run::run_sitl_signed(
            &addr,
            Airframe::cao2019(),
            SitlOptions {
                seed: 3,
                ..Default::default()
            },
            mavftc::link::run::Pace::Lockstep,
            Some(sim_s),
            signing,
            None,
            std::future::pending::<()>(),
        ))
        .unwrap();
    (sitl, comp.stop())
}

#[test]
fn sitl_and_companion_keyed_alike_fly_signed_and_refuse_nothing() {
    let (sitl, run) = lockstep(5.0, true);
    let (plain_sitl, _) = lockstep(5.0, false);
    let ss = sitl.signing.expect("SITL signing summary");
    let cs = run.signing.expect("companion signing summary");
    eprintln!(
        "SITL: in {} out {}; {}",
        sitl.messages_in,
        sitl.messages_out,
        ss.line()
    );
    eprintln!(
        "companion: in {} out {}; {}",
        run.messages_in,
        run.messages_out,
        cs.line()
    );
    eprintln!(
        "setpoints signed {} / unsigned {}; RMSE signed {:?} / unsigned {:?}; lockstep timeouts {}",
        sitl.setpoints_received,
        plain_sitl.setpoints_received,
        sitl.track_rmse_rad_s,
        plain_sitl.track_rmse_rad_s,
        sitl.lockstep_timeouts
    );
    assert!(
        sitl.setpoints_received > 1000,
        "{}",
        sitl.setpoints_received
    );
    // Every frame each way signed, verified, none refused.
    assert_eq!(ss.refused(), 0);
    assert_eq!(cs.refused(), 0);
    assert_eq!(ss.verdicts.signed_ok, sitl.messages_in);
    assert_eq!(cs.verdicts.signed_ok, run.messages_in);
    assert_eq!(
        ss.verdicts.unsigned_accepted + ss.verdicts.unsigned_listed,
        0
    );
    assert_eq!(
        cs.verdicts.unsigned_accepted + cs.verdicts.unsigned_listed,
        0
    );
    assert_eq!((ss.frames_signed, ss.sign_errors), (sitl.messages_out, 0));
    assert_eq!((cs.frames_signed, cs.sign_errors), (run.messages_out, 0));
    // The same flight as without signing.
    assert_eq!(sitl.setpoints_received, plain_sitl.setpoints_received);
    assert_eq!(sitl.track_rmse_rad_s, plain_sitl.track_rmse_rad_s);
    assert!(plain_sitl.signing.is_none());
}

/// What the scripted autopilot heard back, every frame checked with the key.
#[derive(Debug, Default)]
struct Replies {
    setpoints: u64,
    verified: u64,
    not_verified: u64,
}

/// Fly `sim_s` more of simulated time as system 1 component 1, each datagram of one IMU
/// sample's telemetry passed through `wrap` (signing it, or not), listening `listen` for the
/// setpoint. Returns (IMU samples sent, frames sent).
fn fly(
    ap: &mut FakeAutopilot,
    sim_s: f64,
    listen: Duration,
    wrap: &mut dyn FnMut(&[u8]) -> Vec<u8>,
    replies: &mut Replies,
    verifier: &mut Verifier,
) -> (u64, u64) {
    let (mut imu, mut frames) = (0u64, 0u64);
    let until = ap.ap.t_s() + sim_s;
    let mut parser = FrameParser::new();
    let mut rx = vec![0u8; 65536];
    while ap.ap.t_s() < until {
        let mut out = Vec::new();
        ap.ap.step(&mut out);
        if !ap.ap.streams_due(&mut out) {
            continue;
        }
        imu += 1;
        frames += out.len() as u64;
        let mut buf = Vec::new();
        ap.frames(1, 1, &out, &mut buf);
        ap.send_raw(&wrap(&buf));
        let deadline = std::time::Instant::now() + listen;
        let want = replies.setpoints + 1;
        while replies.setpoints < want && std::time::Instant::now() < deadline {
            let Some(n) = ap.recv_raw(&mut rx) else {
                continue;
            };
            parser.push(&rx[..n]);
            while let Some((_, m, _)) = parser.next_frame() {
                match verifier.check(parser.last_frame(), wall_timestamp()) {
                    Ok(mavftc::link::signing::Accepted::Signed { .. }) => replies.verified += 1,
                    _ => replies.not_verified += 1,
                }
                if matches!(m, MavMessage::SET_ATTITUDE_TARGET(_)) {
                    replies.setpoints += 1;
                }
                if let Ok(inb) = mapping::decode(&m) {
                    ap.ap.on_message(&inb, &mut Vec::new());
                }
            }
        }
    }
    (imu, frames)
}

#[test]
fn a_companion_requiring_signing_refuses_unsigned_and_wrongly_signed_frames() {
    let mut cfg = Config::default();
    keyed(&mut cfg, "require", true);
    let c = CompanionUnderTest::start(cfg, OutputMode::Rates);
    let mut ap = FakeAutopilot::new(c.port);
    let mut verifier = Verifier::new(SigningKey::from_bytes(KEY), true);
    let mut replies = Replies::default();
    let short = Duration::from_millis(3);

    let hb = [mapping::sitl_heartbeat(0, true)];
    let mut buf = Vec::new();
    ap.frames(1, 1, &hb, &mut buf);
    ap.send_raw(&buf);
    let (imu_a, frames_a) = fly(
        &mut ap,
        0.4,
        short,
        &mut |b| b.to_vec(),
        &mut replies,
        &mut verifier,
    );
    let after_unsigned = replies.setpoints;

    let mut wrong = Signer::new(SigningKey::from_bytes([0x5a; 32]), 0);
    let mut wrong_sign = |b: &[u8]| common::sign_frames(&mut wrong, b, wall_timestamp());
    let mut buf = Vec::new();
    ap.frames(1, 1, &hb, &mut buf);
    ap.send_raw(&wrong_sign(&buf));
    let (imu_b, frames_b) = fly(
        &mut ap,
        0.4,
        short,
        &mut wrong_sign,
        &mut replies,
        &mut verifier,
    );
    let after_wrong = replies.setpoints;

    let mut right = Signer::new(SigningKey::from_bytes(KEY), 3);
    let mut right_sign = |b: &[u8]| common::sign_frames(&mut right, b, wall_timestamp());
    let mut buf = Vec::new();
    ap.frames(1, 1, &hb, &mut buf);
    ap.send_raw(&right_sign(&buf));
    // Radios inject RADIO_STATUS unsigned: allowed.
    let mut radio = Vec::new();
    ap.frames(
        3,
        68,
        &[MavMessage::RADIO_STATUS(RADIO_STATUS_DATA::default())],
        &mut radio,
    );
    ap.send_raw(&radio);
    let listen = Duration::from_millis(500);
    let (imu_c, frames_c) = fly(
        &mut ap,
        2.0,
        listen,
        &mut right_sign,
        &mut replies,
        &mut verifier,
    );
    let s = c.stop();
    let v = s.signing.expect("signing summary").verdicts;
    eprintln!(
        "unsigned: {imu_a} IMU / {frames_a} frames → {after_unsigned} setpoints; wrong key: {imu_b} IMU / {frames_b} frames → {} setpoints; signed: {imu_c} IMU / {frames_c} frames → {} setpoints",
        after_wrong - after_unsigned,
        replies.setpoints - after_wrong
    );
    eprintln!("companion {}", s.signing.unwrap().line());
    eprintln!(
        "replies verified {} not {}; gyro samples {}; autopilot {:?}",
        replies.verified, replies.not_verified, s.counters.gyro_samples, s.autopilot
    );
    assert_eq!(after_unsigned, 0);
    assert_eq!(after_wrong, 0);
    assert_eq!(replies.setpoints, imu_c, "every signed IMU sample answered");
    assert_eq!(v.refused_unsigned, frames_a + 1);
    assert_eq!(v.bad_signature, frames_b + 1);
    assert_eq!(v.unsigned_listed, 1);
    assert_eq!(v.signed_ok, frames_c + 1);
    assert_eq!(v.replayed + v.stale_new_stream + v.refused_malformed, 0);
    // Refused frames never reached the pipeline: only the signed flight's frames (and its
    // heartbeat, and the radio's RADIO_STATUS) came in.
    assert_eq!(s.messages_in, frames_c + 2);
    assert!(s.counters.gyro_samples >= imu_c);
    assert_eq!(s.autopilot.as_deref(), Some("MavftcSitl sys 1 comp 1"));
    // Every reply verifies with the key.
    assert!(replies.verified >= imu_c);
    assert_eq!(replies.not_verified, 0);
}

#[test]
fn a_bad_key_file_is_a_start_up_error() {
    let mut cfg = Config::default();
    cfg.companion.signing_key_file = FilePath(key_file("short", &[1u8; 31]).display().to_string());
    let addr: Address = "udpin:127.0.0.1:0".parse().unwrap();
    let r = common::runtime().block_on(mavftc::link::run::run_companion(
        &addr,
        Airframe::cao2019(),
        &cfg,
        OutputMode::Rates,
        None,
        async {},
    ));
    let e = r.err().expect("refused");
    let chain = format!("{e}: {}", std::error::Error::source(&e).unwrap());
    eprintln!("{chain}");
    assert!(chain.contains("32 raw bytes"), "{chain}");
    let e = Config::load(None, &["companion.require_signing=true".into()]).unwrap_err();
    assert!(e.to_string().contains("signing_key_file"), "{e}");
}
