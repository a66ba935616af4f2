//! End to end over real loopback sockets against the built-in SITL.
//!
//! 1. `mavftc sitl` and `mavftc run` as separate processes: 10 simulated minutes of nominal
//!    flight with disturbance and gyro noise → the companion declares no fault.
//! 2. The demo's two flights (in one process, real UDP): a stuck elevator is detected and
//!    blamed on the right surface, and in `rates` mode the companion lowers the SITL's
//!    rate-tracking RMSE on the axes the fault disturbs (the ratio is printed).
//! 3. Every fault kind of the SITL's library, injected over the wire with
//!    `MAV_CMD_INJECT_FAILURE` by this test acting as a GCS on the SITL's port, while
//!    `mavftc run` (monitor mode, separate process) watches: each is detected; the delay from
//!    the onset that the SITL reports in FTC_FAULT_TRUTH to the companion's declaration is
//!    printed.
//! 4. Lockstep (`mavftc sitl --lockstep` and `mavftc run --mode rates`, separate processes),
//!    twice with the demo scenario: the two flights are bit-identical and no sample waits out
//!    the lockstep timeout; the speed is printed.

mod common;

use common::{free_udp_port, mavftc, runtime, scratch_dir};
use std::process::Command;

/// `mavftc sitl` on `udpin:127.0.0.1:PORT` at `speedup` × real time for `sim_s` simulated
/// seconds with `seed` (callers add outputs and spawn).
fn sitl_real_time(port: u16, speedup: f64, sim_s: f64, seed: u64) -> Command {
    let mut c = mavftc();
    c.args([
        "sitl",
        "--listen",
        &format!("udpin:127.0.0.1:{port}"),
        "--speedup",
        &speedup.to_string(),
        "--duration",
        &sim_s.to_string(),
        "--seed",
        &seed.to_string(),
    ]);
    c
}

/// `mavftc run` on `udpout:127.0.0.1:PORT` with `extra` arguments, writing its summary to
/// `json`, running until [`stop_companion`].
fn spawn_companion(
    port: u16,
    extra: &[&str],
    json: &std::path::Path,
    stderr: std::process::Stdio,
) -> std::process::Child {
    mavftc()
        .args(["run", "--connect", &format!("udpout:127.0.0.1:{port}")])
        .args(extra)
        .arg("--summary-json")
        .arg(json)
        .stderr(stderr)
        .spawn()
        .unwrap()
}

/// Ends a companion that runs without a duration limit, or with one longer than the flight:
/// SIGINT (Ctrl-C, on which `mavftc run` writes its summary) once the SITL has exited — so a
/// SITL running behind real time on a loaded machine still has its whole flight watched.
fn stop_companion(comp: &mut std::process::Child) -> std::process::ExitStatus {
    let st = Command::new("kill")
        .args(["-INT", &comp.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success(), "kill -INT {}", comp.id());
    comp.wait().unwrap()
}

#[test]
fn ten_nominal_minutes_no_fault_declared() {
    let dir = scratch_dir("e2e");
    let port = free_udp_port();
    let speedup = 20.0;
    let sim_s = 600.0;
    let mut sitl = sitl_real_time(port, speedup, sim_s, 11);
    let mut sitl = sitl
        .arg("--summary-json")
        .arg(dir.join("sitl.json"))
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(200));
    // The companion runs until the SITL has flown its whole flight (see `stop_companion`).
    let mut comp = spawn_companion(
        port,
        &[],
        &dir.join("run.json"),
        std::process::Stdio::null(),
    );
    let st = sitl.wait().unwrap();
    assert!(st.success());
    assert!(stop_companion(&mut comp).success());
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap();
    let c = &run["counters"];
    let samples = c["gyro_samples"].as_u64().unwrap();
    eprintln!(
        "nominal {sim_s} s simulated: {samples} gyro samples, faults declared {}, STATUSTEXT {}",
        c["faults_declared"], c["statustext_sent"]
    );
    assert!(
        samples as f64 > 0.9 * 250.0 * (sim_s - 20.0),
        "companion kept up: {samples} samples"
    );
    assert_eq!(
        c["faults_declared"].as_u64(),
        Some(0),
        "false alarm in nominal flight: {run}"
    );
    assert_eq!(run["final_state"].as_str(), Some("Nominal"));
}

#[test]
fn stuck_elevator_detected_and_rates_mode_lowers_tracking_error() {
    use mavftc::config::Config;
    use mavftc::demo::{DemoOptions, DEMO_SCENARIO};
    use mavftc::link::sitl_face::Scenario;
    let af = mavftc::sitl::Airframe::cao2019();
    let mut scenario = Scenario::from_toml(DEMO_SCENARIO, &af).unwrap();
    scenario.faults.truncate(1); // the stuck elevator at t = 8 s
    let o = DemoOptions {
        duration_s: 16.0,
        speedup: 4.0,
        seed: 1,
        port: 0,
        out: scratch_dir("e2e-demo"),
        quiet: true,
    };
    let r = runtime()
        .block_on(mavftc::demo::run(&af, &Config::default(), &scenario, &o))
        .unwrap();
    let f = &r.faults[0];
    eprintln!(
        "stuck elevator: detected after {:?} ms, blamed {:?}",
        f.delay_ms, f.blamed
    );
    eprintln!(
        "rate RMSE own {:?} / companion {:?} → ratio {:?}",
        r.track_rmse_own_rad_s, r.track_rmse_companion_rad_s, r.rmse_ratio
    );
    assert_eq!(r.false_alarms_before_first_fault, 0);
    assert!(f.delay_ms.is_some_and(|d| d < 250.0), "{f:?}");
    assert_eq!(f.blamed.as_deref(), Some("elevator_left"));
    assert!(
        r.rmse_ratio[0] > 1.1 && r.rmse_ratio[1] > 1.1,
        "ratio {:?}",
        r.rmse_ratio
    );
}

/// One lockstep flight of the demo scenario; returns the SITL summary.
fn lockstep_flight(tag: &str, sim_s: f64) -> serde_json::Value {
    let scenario = concat!(env!("CARGO_MANIFEST_DIR"), "/sitl/scenarios/demo.toml");
    lockstep_flight_with(tag, sim_s, std::path::Path::new(scenario)).0
}

/// One lockstep flight: SITL and companion (rates mode) as separate processes; the companion
/// is stopped (`stop_companion`) when the SITL ends. Returns (SITL summary, companion summary).
fn lockstep_flight_with(
    tag: &str,
    sim_s: f64,
    scenario: &std::path::Path,
) -> (serde_json::Value, serde_json::Value) {
    let dir = scratch_dir(&format!("e2e-lock-{tag}"));
    let port = free_udp_port();
    let mut sitl = mavftc()
        .args([
            "sitl",
            "--listen",
            &format!("udpin:127.0.0.1:{port}"),
            "--lockstep",
            "--duration",
            &sim_s.to_string(),
            "--seed",
            "5",
        ])
        .arg("--scenario")
        .arg(scenario)
        .arg("--summary-json")
        .arg(dir.join("sitl.json"))
        .spawn()
        .unwrap();
    let mut comp = spawn_companion(
        port,
        &[
            "--mode",
            "rates",
            "--set",
            "companion.engage=true",
            "--set",
            "companion.reference_from_boot=true",
        ],
        &dir.join("run.json"),
        std::process::Stdio::null(),
    );
    let st = sitl.wait().unwrap();
    let cs = stop_companion(&mut comp);
    assert!(st.success());
    assert!(cs.success(), "companion exit {cs:?}");
    let read = |f: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join(f)).unwrap()).unwrap()
    };
    (read("sitl.json"), read("run.json"))
}

#[test]
fn rudder_hard_over_beyond_authority_is_degraded_over_the_wire() {
    // The rudder is the only yaw surface: hard over, the others cannot make up its moment.
    let dir = scratch_dir("e2e-degraded");
    let scenario = dir.join("rudder_hard_over.toml");
    std::fs::write(
        &scenario,
        "sigma_rad_s2 = 0.1\ngyro_noise_std_rad_s = 0.002\nreference_scale = 0.3\n\
         [[fault]]\nunit = \"surface\"\nindex = 4\nonset_s = 6.0\n\
         fault = { kind = \"hard_over\", positive = true }\n",
    )
    .unwrap();
    let (_, run) = lockstep_flight_with("degraded", 14.0, &scenario);
    eprintln!(
        "rudder hard-over: final state {}, detections {}",
        run["final_state"], run["detections"]
    );
    assert_eq!(run["final_state"].as_str(), Some("Degraded"), "{run}");
}

#[test]
fn lockstep_flights_are_bit_identical() {
    let sim_s = 20.0;
    let a = lockstep_flight("a", sim_s);
    let b = lockstep_flight("b", sim_s);
    for s in [&a, &b] {
        eprintln!(
            "lockstep {sim_s} s: {:.2} s wall ({:.0}x real time), setpoints {}, timeouts {}, rate RMSE {}",
            s["wall_time_s"].as_f64().unwrap(),
            sim_s / s["wall_time_s"].as_f64().unwrap(),
            s["setpoints_received"],
            s["lockstep_timeouts"],
            s["track_rmse_rad_s"]
        );
        assert_eq!(s["lockstep_timeouts"].as_u64(), Some(0), "{s}");
        assert!((s["sim_time_s"].as_f64().unwrap() - sim_s).abs() < 1e-6);
    }
    // Physics, setpoints and tracking agree to the bit (wall time and the companion's
    // wall-clock-paced reports may differ).
    assert_eq!(a["setpoints_received"], b["setpoints_received"]);
    assert_eq!(a["track_rmse_rad_s"], b["track_rmse_rad_s"]);
    assert_eq!(a["sim_time_s"], b["sim_time_s"]);
}

/// A GCS on the SITL's UDP port: follows the simulation time from HIGHRES_IMU and the
/// companion's FTC_STATUS (which the SITL forwards between its clients), sends
/// `MAV_CMD_INJECT_FAILURE(unit, type, instance)` once t ≥ `at_s` and the companion has been
/// armed (finite residual threshold) for `ARMED_BEFORE_S` — so a companion that a loaded
/// machine starts late still watches a nominal stretch before the fault — and returns
/// (ACK result, onset reported in FTC_FAULT_TRUTH) when the SITL stops sending.
fn gcs_inject(
    port: u16,
    at_s: f64,
    unit: f32,
    ty: f32,
    instance: f32,
) -> (Option<u8>, Option<f64>) {
    use mavftc::link::dialect::MavMessage;
    use mavftc::link::frame::{encode, FrameParser};
    use mavftc::link::mapping;
    let sock = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    sock.set_read_timeout(Some(std::time::Duration::from_millis(20)))
        .unwrap();
    let peer = format!("127.0.0.1:{port}");
    let mut seq = 0u8;
    let mut send = |m: &MavMessage| {
        let mut v = Vec::new();
        encode(
            mavlink_core::MavHeader {
                system_id: 255,
                component_id: 190,
                sequence: seq,
            },
            m,
            &mut v,
        );
        seq = seq.wrapping_add(1);
        let _ = sock.send_to(&v, &peer);
    };
    let mut parser = FrameParser::new();
    let mut buf = [0u8; 4096];
    let (mut sent, mut ack, mut onset) = (false, None, None);
    let mut last_rx = std::time::Instant::now();
    let mut last_hb = std::time::Instant::now() - std::time::Duration::from_secs(2);
    let mut t_s = 0.0;
    const ARMED_BEFORE_S: f64 = 1.0;
    let mut armed_at_s: Option<f64> = None;
    while last_rx.elapsed() < std::time::Duration::from_secs(1) {
        if last_hb.elapsed() >= std::time::Duration::from_millis(500) {
            send(&mapping::companion_heartbeat());
            last_hb = std::time::Instant::now();
        }
        if !sent && t_s >= at_s && armed_at_s.is_some_and(|a| t_s >= a + ARMED_BEFORE_S) {
            let cmd = mapping::command_long(
                (1, 1),
                mapping::ids::CMD_INJECT_FAILURE,
                [unit, ty, instance, 0.0, 0.0, 0.0, 0.0],
            )
            .unwrap();
            send(&cmd);
            sent = true;
        }
        let Ok(n) = sock.recv(&mut buf) else { continue };
        last_rx = std::time::Instant::now();
        parser.push(&buf[..n]);
        while let Some((_, m, _)) = parser.next_frame() {
            match m {
                MavMessage::HIGHRES_IMU(d) => t_s = d.time_usec as f64 * 1e-6,
                MavMessage::FTC_STATUS(st)
                    if armed_at_s.is_none() && st.residual_threshold.is_finite() =>
                {
                    armed_at_s = Some(t_s)
                }
                MavMessage::COMMAND_ACK(a)
                    if a.command as u32 == mapping::ids::CMD_INJECT_FAILURE =>
                {
                    ack = Some(a.result as u8)
                }
                MavMessage::FTC_FAULT_TRUTH(f) if f.fault_count > 0 && onset.is_none() => {
                    onset = Some(f.onset_s[0] as f64)
                }
                _ => {}
            }
        }
    }
    (ack, onset)
}

#[test]
fn every_fault_kind_injected_over_the_wire_is_detected() {
    // (name, FAILURE_UNIT, FAILURE_TYPE, instance): gyro q (instance 2) and the left
    // elevator (servo instance 3); the SITL's mapping onto its fault library is the table in
    // `SitlAutopilot::inject_failure`.
    let cases: [(&str, f32, f32, f32); 12] = [
        ("gyro off (reads 0)", 0.0, 1.0, 2.0),
        ("gyro stuck", 0.0, 2.0, 2.0),
        ("gyro garbage (noise 0.5 rad/s)", 0.0, 3.0, 2.0),
        ("gyro wrong (bias 0.2 rad/s)", 0.0, 4.0, 2.0),
        ("gyro slow (drift 0.02 rad/s^2)", 0.0, 5.0, 2.0),
        ("gyro intermittent bias", 0.0, 7.0, 2.0),
        ("servo off (float)", 102.0, 1.0, 3.0),
        ("servo stuck", 102.0, 2.0, 3.0),
        ("servo garbage (hard-over)", 102.0, 3.0, 3.0),
        ("servo wrong (bias 0.1 rad)", 102.0, 4.0, 3.0),
        ("servo slow (effectiveness 0.5)", 102.0, 5.0, 3.0),
        ("servo intermittent stuck", 102.0, 7.0, 3.0),
    ];
    // Injected at 6 s, or later if the companion is armed late (see `gcs_inject`); the
    // flight leaves ≥ 12 s after that for the slowest detections (drift, LOE: ≈ 1.4 s).
    let (at_s, sim_s, speedup) = (6.0, 24.0, 10.0);
    let dir = scratch_dir("e2e-kinds");
    let mut missed = Vec::new();
    for (i, (name, unit, ty, inst)) in cases.iter().enumerate() {
        let port = free_udp_port();
        let mut sitl = sitl_real_time(port, speedup, sim_s, 20 + i as u64);
        // Both processes' stderr is kept beside their summaries for a failure's post-mortem.
        let log = |f: String| std::fs::File::create(dir.join(f)).unwrap();
        let mut sitl = sitl.stderr(log(format!("sitl{i}.log"))).spawn().unwrap();
        let json = dir.join(format!("run{i}.json"));
        let mut comp = spawn_companion(port, &[], &json, log(format!("run{i}.log")).into());
        let (ack, onset) = gcs_inject(port, at_s, *unit, *ty, *inst);
        assert!(sitl.wait().unwrap().success());
        assert!(stop_companion(&mut comp).success());
        assert_eq!(
            ack,
            Some(0),
            "{name}: INJECT_FAILURE not accepted (or never sent: companion not armed; logs: {})",
            dir.display()
        );
        let onset = onset.unwrap_or_else(|| panic!("{name}: no FTC_FAULT_TRUTH"));
        let run: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        let dets = run["detections"].as_array().unwrap();
        let early = dets
            .iter()
            .filter(|d| d["sample_t_s"].as_f64().unwrap() < onset)
            .count();
        let det = dets
            .iter()
            .find(|d| d["sample_t_s"].as_f64().unwrap() >= onset);
        match det {
            Some(d) => eprintln!(
                "{name:32} onset {onset:6.3} s  detected after {:6.0} ms  first blamed: {}",
                (d["sample_t_s"].as_f64().unwrap() - onset) * 1e3,
                d["blamed"].as_str().unwrap_or("?")
            ),
            None => {
                eprintln!(
                    "{name:32} onset {onset:6.3} s  NOT DETECTED (logs: {})",
                    dir.display()
                );
                missed.push(*name);
            }
        }
        assert_eq!(early, 0, "{name}: declared before the onset: {dets:?}");
    }
    assert!(missed.is_empty(), "not detected: {missed:?}");
}
