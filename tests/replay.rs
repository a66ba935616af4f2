//! Telemetry logs and their replay.
//!
//! (a) writer → reader round trip through files: MAVLink 1 and 2 frames, an id our dialect
//!     does not define, garbage between records and a truncated tail, every byte accounted.
//! (b) a live run (`mavftc sitl` with the demo scenario's faults, `mavftc run --tlog`, monitor
//!     mode, separate processes over loopback UDP) replayed with `mavftc replay --json`: the
//!     replay's supervisor transitions equal the live run's (same state sequence, times within
//!     one sample).
//! (c) every `*.tlog` of the shared ArduPlane flights (`$MAVFTC_SHARED/data/arduplane` or
//!     `<repo>/../shared/data/arduplane`; skipped with a message if absent) reads clean.
//! (d) `--ignored`: the replay speed on `nominal_calm.tlog`, printed (no timing assertion).

mod common;

use common::{free_udp_port, mavftc, scratch_dir};
use mavftc::link::dialect::*;
use mavftc::link::tlog::{TlogReader, TlogWriter};
use mavlink_core::MavHeader;
use std::path::PathBuf;
use std::process::Command;

fn hb_frame(seq: u8, v1: bool) -> Vec<u8> {
    let msg = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_FIXED_WING,
        autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    });
    let h = MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: seq,
    };
    let mut v = Vec::new();
    if v1 {
        mavlink_core::write_v1_msg(&mut v, h, &msg).unwrap();
    } else {
        mavlink_core::write_v2_msg(&mut v, h, &msg).unwrap();
    }
    v
}

#[test]
fn a_writer_reader_round_trip_with_garbage_and_a_truncated_tail() {
    let dir = scratch_dir("replay-roundtrip");
    let p = dir.join("rt.tlog");
    let t0 = 1_765_000_000_000_000u64;
    let mut w = TlogWriter::create(&p).unwrap();
    for k in 0..10u8 {
        w.write_record(t0 + k as u64 * 10_000, &hb_frame(k, k % 2 == 0))
            .unwrap();
    }
    w.flush().unwrap();
    drop(w);
    let mut bytes = std::fs::read(&p).unwrap();
    // Garbage after the 5th record, an AHRS2-like record of an id we do not know, and a cut
    // last record.
    let rec = 8 + hb_frame(0, false).len();
    let at = 3 * (8 + hb_frame(0, true).len()) + 2 * rec;
    let garbage = [0x00u8, 0xFD, 0x07, 0xFE, 0xFE, 0x99];
    bytes.splice(at..at, garbage);
    let mut unknown = (t0 + 95_000).to_be_bytes().to_vec();
    unknown.extend([0xFD, 4, 0, 0, 1, 1, 1, 178, 0, 0, 1, 2, 3, 4, 0x55, 0x66]);
    bytes.extend(&unknown);
    let mut tail = (t0 + 99_000).to_be_bytes().to_vec();
    tail.extend(&hb_frame(99, false)[..7]);
    bytes.extend(&tail);
    std::fs::write(&p, &bytes).unwrap();

    let mut r = TlogReader::open(&p).unwrap();
    let got: Vec<(u64, u8, bool)> = (&mut r)
        .map(|m| {
            (
                m.time_us - t0,
                m.header.sequence,
                m.version == mavlink_core::MavlinkVersion::V1,
            )
        })
        .collect();
    let want: Vec<(u64, u8, bool)> = (0..10u8)
        .map(|k| (k as u64 * 10_000, k, k % 2 == 0))
        .collect();
    assert_eq!(got, want);
    let s = r.stats();
    println!("{}", s.line());
    assert_eq!(s.v1_frames, 5);
    assert_eq!(s.unknown_ids.get(&178), Some(&1));
    assert_eq!(s.skipped_bytes, garbage.len() as u64);
    assert_eq!(s.resyncs, 1);
    assert_eq!(s.truncated_tail_bytes, tail.len() as u64);
    assert_eq!(
        s.bytes_total,
        s.bytes_in_records + s.skipped_bytes + s.truncated_tail_bytes
    );
}

fn json(bytes: &[u8]) -> serde_json::Value {
    serde_json::from_slice(bytes).unwrap()
}

/// (state sequence, sample times) of a `transitions` array.
fn transitions(v: &serde_json::Value) -> (Vec<(String, String)>, Vec<f64>) {
    let a = v["transitions"].as_array().unwrap();
    let seq = a
        .iter()
        .map(|t| {
            (
                t["from"].as_str().unwrap().to_string(),
                t["to"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    let times = a
        .iter()
        .map(|t| t["sample_t_s"].as_f64().unwrap())
        .collect();
    (seq, times)
}

#[test]
fn b_a_recorded_live_run_replays_to_the_same_transitions() {
    let dir = scratch_dir("replay-live");
    let port = free_udp_port();
    let tlog = dir.join("live.tlog");
    let run_json = dir.join("run.json");
    let scenario = concat!(env!("CARGO_MANIFEST_DIR"), "/sitl/scenarios/demo.toml");
    let mut sitl = mavftc()
        .args(["sitl", "--listen", &format!("udpin:127.0.0.1:{port}")])
        .args(["--speedup", "2", "--duration", "22", "--seed", "3"])
        .args(["--scenario", scenario])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut comp = mavftc()
        .args(["run", "--connect", &format!("udpout:127.0.0.1:{port}")])
        .arg("--tlog")
        .arg(&tlog)
        .arg("--summary-json")
        .arg(&run_json)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    assert!(sitl.wait().unwrap().success());
    let st = Command::new("kill")
        .args(["-INT", &comp.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    assert!(comp.wait().unwrap().success());
    let live = json(&std::fs::read(&run_json).unwrap());
    let out = dir.join("replay");
    let o = mavftc()
        .arg("replay")
        .arg(&tlog)
        .arg("--json")
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    eprintln!("{}", String::from_utf8_lossy(&o.stderr).trim());
    let rep = json(&o.stdout);
    assert!(
        live["tlog"]["records"].as_u64().unwrap() > 1000,
        "{}",
        live["tlog"]
    );
    assert_eq!(live["tlog"]["write_errors"], 0);
    assert!(rep["tlog"]["bad_records"] == 0 && rep["tlog"]["truncated_tail_bytes"] == 0);
    assert!(
        rep["own_frames_skipped"].as_u64().unwrap() > 0,
        "our own frames are in the log"
    );
    let (live_seq, live_t) = transitions(&live);
    let (rep_seq, rep_t) = transitions(&rep);
    println!("live transitions {live_seq:?} at {live_t:?}");
    println!("replay transitions {rep_seq:?} at {rep_t:?}");
    assert!(
        live_seq.len() >= 2,
        "the demo's faults move the supervisor: {live_seq:?}"
    );
    assert_eq!(rep_seq, live_seq);
    // One sample: the SITL's gyro period, from the replay's trace.
    let csv = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    let ts: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    let mut dts: Vec<f64> = ts
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .collect();
    dts.sort_by(f64::total_cmp);
    let sample_s = dts[dts.len() / 2];
    for (a, b) in live_t.iter().zip(&rep_t) {
        assert!(
            (a - b).abs() <= sample_s + 1e-9,
            "live {a} vs replay {b} (sample {sample_s} s)"
        );
    }
    assert!(out.join("residual.svg").is_file());
    assert_eq!(
        live["detections"].as_array().unwrap().len(),
        rep["detections"].as_array().unwrap().len()
    );
}

/// The shared ArduPlane flights' folder, if present.
fn shared_logs() -> Option<PathBuf> {
    let base = std::env::var_os("MAVFTC_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared")));
    let d = base.join("data/arduplane");
    if d.is_dir() {
        Some(d)
    } else {
        println!("SKIPPED: {} absent (set MAVFTC_SHARED)", d.display());
        None
    }
}

fn tlogs(d: &std::path::Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "tlog"))
        .collect();
    v.sort();
    v
}

#[test]
fn c_every_shared_arduplane_tlog_reads_clean() {
    let Some(d) = shared_logs() else { return };
    for p in tlogs(&d) {
        let mut r = TlogReader::open(&p).unwrap();
        let n = (&mut r).count() as u64;
        let s = r.stats();
        println!("{}: {}", p.display(), s.line());
        assert!(s.clean(), "{}: {s:?}", p.display());
        assert_eq!(n, s.messages);
        assert_eq!(s.time_backwards, 0, "{}", p.display());
        // Gyro, servo and attitude telemetry are all there, at the fast rate.
        for id in [105u32, 36, 30] {
            let c = s.by_id.get(&id).copied().unwrap_or(0);
            assert!(c > 1000, "{}: id {id} only {c} times", p.display());
        }
    }
}

#[test]
#[ignore = "prints the replay speed on the shared nominal_calm.tlog (a figure, not a check)"]
fn d_replay_speed_on_nominal_calm() {
    let Some(d) = shared_logs() else { return };
    let p = d.join("nominal_calm.tlog");
    let cfg = mavftc::config::Config::default();
    let af = mavftc::sitl::Airframe::cao2019();
    let opts = mavftc::link::replay::ReplayOptions::default();
    for _ in 0..3 {
        let t = std::time::Instant::now();
        let r = mavftc::link::replay::replay_file(&p, af.clone(), &cfg, &opts).unwrap();
        let wall = t.elapsed().as_secs_f64();
        println!(
            "replay of {}: {:.1} s of log in {:.3} s wall = {:.0}× real time ({} messages in)",
            p.display(),
            r.report.log_duration_s,
            wall,
            r.report.log_duration_s / wall,
            r.report.messages_in
        );
    }
}

#[test]
fn d_the_channel_map_comes_from_a_parameter_file() {
    // `--params vehicle.parm`: the map is the vehicle's SERVOn_*, said on stderr, used from
    // the first sample (no download asked for); a missing file is an error naming it.
    let Some(d) = shared_logs() else { return };
    let af = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/airframes/arduplane-plane.identified.toml"
    );
    let o = mavftc()
        .arg("replay")
        .arg(d.join("aileron_hardover.tlog"))
        .args(["--airframe", af, "--json", "--params"])
        .arg(d.join("vehicle.parm"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("channels from") && err.contains("aileron=1 elevator=2 rudder=4"),
        "{err}"
    );
    let rep = json(&o.stdout);
    assert!(!rep["detections"].as_array().unwrap().is_empty(), "{rep}");
    let o = mavftc()
        .arg("replay")
        .arg(d.join("aileron_hardover.tlog"))
        .args(["--airframe", af, "--params", "/nonexistent/vehicle.parm"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent/vehicle.parm"));
}

#[test]
fn e_a_log_without_accelerometer_is_said_once_and_counted() {
    // The recorded ArduPlane flight (in the repository) carries the gyro only in ATTITUDE (no
    // HIGHRES_IMU): the identified airframe's specific-force gains then see the steady-flight
    // estimate (`companion.steady_specific_force`), which the companion says once and counts; a
    // log with HIGHRES_IMU counts none.
    let (af, rep) = replay_recorded("arduplane-plane.identified.toml");
    let n = rep["counters"]["no_specific_force"].as_u64().unwrap();
    let samples = rep["counters"]["gyro_samples"].as_u64().unwrap();
    assert!(n > samples / 2, "{n} of {samples}");
    assert_eq!(no_accelerometer_said(&rep), 1, "{}", rep["events"]);
    let Some(d) = shared_logs() else { return };
    let o = mavftc()
        .arg("replay")
        .arg(d.join("nominal_calm.tlog"))
        .args(["--airframe", &af, "--json"])
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_eq!(json(&o.stdout)["counters"]["no_specific_force"], 0);
}

/// The replay report of the recorded, accelerometer-free flight with `airframes/<airframe>`,
/// and that airframe's path.
fn replay_recorded(airframe: &str) -> (String, serde_json::Value) {
    let repo = env!("CARGO_MANIFEST_DIR");
    let af = format!("{repo}/airframes/{airframe}");
    let log = format!("{repo}/tests/arduplane/recorded/nominal_breeze_seed41.tlog");
    let o = mavftc()
        .args(["replay", &log, "--airframe", &af, "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    (af, json(&o.stdout))
}

/// How many times the replay said "FTC no accel…" (the fallback of the specific force).
fn no_accelerometer_said(rep: &serde_json::Value) -> usize {
    rep["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["text"].as_str().unwrap_or("").starts_with("FTC no accel"))
        .count()
}

#[test]
fn f_an_airframe_identified_on_the_steady_flight_specific_force_needs_no_accelerometer() {
    // `airframes/arduplane-plane.steady.toml` (`identify.steady_specific_force = true`) says
    // `specific_force_source = "steady_flight"`: it is fed the estimate it was identified on,
    // so the accelerometer-free log is not judged "without" anything, and nothing is said.
    let (af, rep) = replay_recorded("arduplane-plane.steady.toml");
    let text = std::fs::read_to_string(&af).unwrap();
    assert!(text.contains("specific_force_source = \"steady_flight\""));
    assert_eq!(rep["counters"]["no_specific_force"], 0);
    assert_eq!(no_accelerometer_said(&rep), 0, "{}", rep["events"]);
}
