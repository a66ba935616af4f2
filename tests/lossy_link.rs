//! A lossy link between `mavftc sitl` and `mavftc run` (separate processes): a loopback UDP
//! proxy ([`common::LossyProxy`], seeded) drops, duplicates, delays (hence reorders) the
//! datagrams of both directions and cuts the link once for a second. In a nominal flight
//! the companion keeps running, counts the duplicates and out-of-order samples, declares no
//! fault, reports the telemetry loss of the cut and the recovery after it, and its reports
//! flow again after the cut. The counts are printed.
//!
//! Rates (per datagram, each direction): drop 2 %, duplicate 2 %, delay 5 % by 5-30 ms (the
//! IMU stream is 250 Hz, so a delayed datagram is overtaken by 1-7 later ones); cut from
//! 8.0 s to 9.0 s after the proxy starts (5× the companion's 200 ms stale timeout).

mod common;
use common::{free_udp_port, mavftc, scratch_dir, Impairments, LossyProxy};
use std::process::Stdio;
use std::time::Duration;

const CUT_AT: Duration = Duration::from_millis(8000);
const CUT_LEN: Duration = Duration::from_millis(1000);

#[test]
fn nominal_flight_through_a_lossy_link() {
    let dir = scratch_dir("lossy");
    let sitl_port = free_udp_port();
    let sim_s = 20.0;
    let mut sitl = mavftc()
        .args(["sitl", "--listen", &format!("udpin:127.0.0.1:{sitl_port}")])
        .args([
            "--speedup",
            "1",
            "--seed",
            "21",
            "--duration",
            &sim_s.to_string(),
        ])
        .arg("--summary-json")
        .arg(dir.join("sitl.json"))
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let imp = Impairments {
        drop: 0.02,
        duplicate: 0.02,
        delay: 0.05,
        delay_ms: (5, 30),
        cut: Some((CUT_AT, CUT_LEN)),
    };
    let proxy = LossyProxy::start(sitl_port, imp, 0x105_51);
    let stderr = std::fs::File::create(dir.join("run.stderr")).unwrap();
    let mut comp = mavftc()
        .args([
            "run",
            "--connect",
            &format!("udpout:127.0.0.1:{}", proxy.port),
        ])
        .arg("--summary-json")
        .arg(dir.join("run.json"))
        .stderr(stderr)
        .spawn()
        .unwrap();
    assert!(sitl.wait().unwrap().success());
    let st = std::process::Command::new("kill")
        .args(["-INT", &comp.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let cs = comp.wait().unwrap();
    let ((up, tap), down) = proxy.stop();
    assert!(cs.success(), "companion exit {cs:?}");

    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap();
    let log = std::fs::read_to_string(dir.join("run.stderr")).unwrap();
    let c = &run["counters"];
    eprintln!("proxy SITL → companion: {down:?}");
    eprintln!("proxy companion → SITL: {up:?}");
    eprintln!(
        "companion: gyro samples {}, duplicates {}, out of order {}, gap resets {}, \
         telemetry losses {}, faults declared {}, STATUSTEXT {}, final state {}",
        c["gyro_samples"],
        c["duplicates"],
        c["out_of_order"],
        c["gap_resets"],
        c["telemetry_losses"],
        c["faults_declared"],
        c["statustext_sent"],
        run["final_state"]
    );
    eprintln!("companion frames: {}", run["frames"]);
    for (t, s) in &tap.statustext {
        eprintln!("  proxy saw STATUSTEXT at {t:.2} s: {s}");
    }
    let (cut0, cut1) = (CUT_AT.as_secs_f64(), (CUT_AT + CUT_LEN).as_secs_f64());
    let after = tap.ftc_status.iter().filter(|&&t| t > cut1 + 1.0).count();
    let before = tap.ftc_status.iter().filter(|&&t| t < cut0).count();
    eprintln!("FTC_STATUS seen by the proxy: {before} before the cut, {after} from 1 s after it");

    // The impairments happened (both directions), and the companion saw their effects.
    for d in [&up, &down] {
        assert!(d.dropped > 0 && d.duplicated > 0 && d.reordered > 0 && d.cut_dropped > 0);
    }
    assert!(c["duplicates"].as_u64().unwrap() > 0, "{c}");
    assert!(c["out_of_order"].as_u64().unwrap() > 0, "{c}");
    // Nominal flight: no fault, whatever the link did.
    assert_eq!(c["faults_declared"].as_u64(), Some(0), "{run}");
    assert_eq!(run["final_state"].as_str(), Some("Nominal"), "{run}");
    // The cut: reported, and the recovery after it.
    assert!(c["telemetry_losses"].as_u64().unwrap() >= 1, "{c}");
    assert!(log.contains("telemetry lost"), "{log}");
    assert!(log.contains("telemetry back"), "{log}");
    // The companion kept working: most of the ~250 Hz stream admitted, reports resumed.
    let samples = c["gyro_samples"].as_u64().unwrap();
    assert!(samples as f64 > 0.8 * 250.0 * (sim_s - 3.0), "{samples}");
    assert!(
        before > 0 && after > 0,
        "reports before {before} / after {after}"
    );
}
