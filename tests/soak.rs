//! Soak: `mavftc sitl --lockstep` and `mavftc run --mode rates` (separate processes) for N
//! simulated hours of nominal flight. Ignored by default; run with
//!
//!     MAVFTC_SOAK_HOURS=10 CARGO_BUILD_JOBS=1 cargo test --release --test soak -- --ignored --nocapture
//!
//! (`MAVFTC_SOAK_HOURS` in simulated hours, default 10; fractions allowed, e.g. 0.2).
//!
//! A GCS-like observer on the SITL's port (the SITL forwards between its clients) follows the
//! simulated time from HIGHRES_IMU and counts the companion's FTC_STATUS and STATUSTEXT. At
//! the first simulated minute, at every tenth of the run and just before the end it prints,
//! for both processes, VmRSS (kB, `/proc/<pid>/status`) and CPU (utime + stime from
//! `/proc/<pid>/stat`, as % of one core over the interval); at the end the SITL's and the
//! companion's summaries (counters). It asserts: RSS of each process grew by at most
//! `RSS_SLACK_KB` from the first minute to the end; no lockstep timeout (no missed
//! setpoint) and ≥ 99.9 % of the 250 Hz IMU samples answered by a setpoint; no fault
//! declared and the supervisor still NOMINAL.

mod common;
use common::{free_udp_port, mavftc, scratch_dir};
use std::process::Stdio;
use std::time::{Duration, Instant};

/// Largest RSS growth (kB) allowed from the first simulated minute to the end.
const RSS_SLACK_KB: i64 = 1024;
/// IMU stream rate of the SITL (Hz).
const IMU_HZ: f64 = 250.0;

/// VmRSS (kB) and CPU time (s) of `pid`, from /proc.
fn usage(pid: u32) -> Option<(i64, f64)> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let rss = status
        .lines()
        .find(|l| l.starts_with("VmRSS:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()?;
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the command name (which may contain spaces) closed by ')'.
    let rest: Vec<&str> = stat.rsplit_once(')')?.1.split_whitespace().collect();
    let ticks: f64 = rest.get(11)?.parse::<f64>().ok()? + rest.get(12)?.parse::<f64>().ok()?;
    // SAFETY: sysconf has no preconditions.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64;
    Some((rss, ticks / hz))
}

/// One measurement of both processes.
#[derive(Clone, Copy)]
struct Sample {
    sim_s: f64,
    wall: Instant,
    sitl: (i64, f64),
    comp: (i64, f64),
    ftc_status: u64,
}

fn print_sample(label: &str, s: &Sample, prev: Option<&Sample>) {
    let cpu = |now: f64, before: f64, dt: f64| 100.0 * (now - before) / dt.max(1e-9);
    let (cs, cc) = match prev {
        Some(p) => {
            let dt = s.wall.duration_since(p.wall).as_secs_f64();
            (cpu(s.sitl.1, p.sitl.1, dt), cpu(s.comp.1, p.comp.1, dt))
        }
        None => (f64::NAN, f64::NAN),
    };
    eprintln!(
        "soak {label:>6} sim {:9.1} s | SITL RSS {:7} kB CPU {:7.1} s ({cs:5.1} %) | \
         companion RSS {:7} kB CPU {:7.1} s ({cc:5.1} %) | FTC_STATUS seen {}",
        s.sim_s, s.sitl.0, s.sitl.1, s.comp.0, s.comp.1, s.ftc_status
    );
}

/// The observer: registers as a GCS on the SITL's port, follows the simulated time and
/// samples both processes at `checkpoints` (simulated s). Returns the samples (the last one
/// taken as the simulated time reached the last checkpoint) and the STATUSTEXT seen.
fn observe(port: u16, pids: (u32, u32), checkpoints: &[f64]) -> (Vec<Sample>, Vec<String>) {
    use mavftc::link::dialect::MavMessage;
    use mavftc::link::frame::{encode, FrameParser};
    use mavftc::link::mapping::{self, decode, Inbound};
    let sock = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    sock.set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let peer = format!("127.0.0.1:{port}");
    let mut hb = Vec::new();
    let h = mavlink_core::MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    };
    encode(h, &mapping::companion_heartbeat(), &mut hb);
    let mut parser = FrameParser::new();
    let mut buf = vec![0u8; 65536];
    let (mut samples, mut texts) = (Vec::new(), Vec::new());
    let (mut sim_s, mut ftc, mut next) = (0.0, 0u64, 0usize);
    let mut last_hb = Instant::now() - Duration::from_secs(2);
    let mut last_rx = Instant::now();
    while next < checkpoints.len() && last_rx.elapsed() < Duration::from_secs(10) {
        if last_hb.elapsed() >= Duration::from_secs(1) {
            let _ = sock.send_to(&hb, &peer);
            last_hb = Instant::now();
        }
        let Ok(n) = sock.recv(&mut buf) else { continue };
        last_rx = Instant::now();
        parser.push(&buf[..n]);
        while let Some((_, m, _)) = parser.next_frame() {
            match &m {
                MavMessage::HIGHRES_IMU(d) => sim_s = d.time_usec as f64 * 1e-6,
                MavMessage::FTC_STATUS(_) => ftc += 1,
                MavMessage::STATUSTEXT(_) => {
                    if let Ok(Inbound::StatusText { text, .. }) = decode(&m) {
                        texts.push(format!("[sim {sim_s:.1} s] {text}"));
                    }
                }
                _ => {}
            }
        }
        if next < checkpoints.len() && sim_s >= checkpoints[next] {
            let (Some(sitl), Some(comp)) = (usage(pids.0), usage(pids.1)) else {
                break;
            };
            let s = Sample {
                sim_s,
                wall: Instant::now(),
                sitl,
                comp,
                ftc_status: ftc,
            };
            let label = if next == 0 { "start" } else { "" };
            print_sample(label, &s, samples.last());
            samples.push(s);
            next += 1;
        }
    }
    (samples, texts)
}

#[test]
#[ignore = "long: run with MAVFTC_SOAK_HOURS=<simulated hours> and --ignored"]
fn soak_lockstep_rss_flat_no_missed_setpoint() {
    let hours: f64 = std::env::var("MAVFTC_SOAK_HOURS")
        .ok()
        .map(|h| {
            h.parse()
                .expect("MAVFTC_SOAK_HOURS: a number of simulated hours")
        })
        .unwrap_or(10.0);
    let sim_s = hours * 3600.0;
    assert!(sim_s > 120.0, "a soak needs more than 2 simulated minutes");
    let dir = scratch_dir("soak");
    let port = free_udp_port();
    let wall0 = Instant::now();
    let mut sitl = mavftc()
        .args([
            "sitl",
            "--listen",
            &format!("udpin:127.0.0.1:{port}"),
            "--lockstep",
        ])
        .args(["--duration", &sim_s.to_string(), "--seed", "7"])
        .arg("--summary-json")
        .arg(dir.join("sitl.json"))
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut comp = mavftc()
        .args(["run", "--connect", &format!("udpout:127.0.0.1:{port}")])
        .args(["--mode", "rates", "--set", "companion.engage=true"])
        .args(["--set", "companion.reference_from_boot=true"])
        .arg("--summary-json")
        .arg(dir.join("run.json"))
        .stderr(std::fs::File::create(dir.join("run.stderr")).unwrap())
        .spawn()
        .unwrap();
    // First minute, each tenth of the run, and 1 s before the end.
    let mut checkpoints = vec![60.0];
    checkpoints.extend(
        (1..10)
            .map(|i| sim_s * i as f64 / 10.0)
            .filter(|&t| t > 60.0),
    );
    checkpoints.push(sim_s - 1.0);
    let (samples, texts) = observe(port, (sitl.id(), comp.id()), &checkpoints);
    let st = sitl.wait().unwrap();
    let _ = std::process::Command::new("kill")
        .args(["-INT", &comp.id().to_string()])
        .status();
    let cs = comp.wait().unwrap();
    assert!(
        st.success() && cs.success(),
        "exit: SITL {st:?}, companion {cs:?}"
    );
    let read = |f: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join(f)).unwrap()).unwrap()
    };
    let (s, run) = (read("sitl.json"), read("run.json"));
    let wall = wall0.elapsed().as_secs_f64();
    eprintln!(
        "soak {hours} h simulated in {wall:.0} s wall ({:.0}× real time)",
        sim_s / wall
    );
    eprintln!(
        "SITL: setpoints received {}, lockstep timeouts {}, messages in {} out {}, frames {}, \
         rejected values {}",
        s["setpoints_received"],
        s["lockstep_timeouts"],
        s["messages_in"],
        s["messages_out"],
        s["frames"],
        s["rejected_values"]
    );
    eprintln!("companion counters: {}", run["counters"]);
    eprintln!(
        "companion: frames {}, send errors {}, reports dropped {}, setpoint latency {}",
        run["frames"], run["send_errors"], run["reports_dropped"], run["setpoint_latency"]
    );
    for t in &texts {
        eprintln!("  STATUSTEXT {t}");
    }

    assert_eq!(samples.len(), checkpoints.len(), "observer lost the SITL");
    let (first, last) = (samples[0], samples[samples.len() - 1]);
    let growth = (last.sitl.0 - first.sitl.0, last.comp.0 - first.comp.0);
    eprintln!(
        "RSS growth after the first minute: SITL {} kB, companion {} kB",
        growth.0, growth.1
    );
    let setpoints = s["setpoints_received"].as_u64().unwrap() as f64;
    eprintln!(
        "setpoints / IMU samples: {:.6}",
        setpoints / (IMU_HZ * sim_s)
    );
    assert_eq!(
        s["lockstep_timeouts"].as_u64(),
        Some(0),
        "missed setpoints: {s}"
    );
    assert!(setpoints >= 0.999 * IMU_HZ * sim_s, "setpoints {setpoints}");
    assert_eq!(
        run["counters"]["faults_declared"].as_u64(),
        Some(0),
        "{run}"
    );
    assert_eq!(run["final_state"].as_str(), Some("Nominal"));
    assert!(growth.0 <= RSS_SLACK_KB, "SITL RSS grew {} kB", growth.0);
    assert!(
        growth.1 <= RSS_SLACK_KB,
        "companion RSS grew {} kB",
        growth.1
    );
}
