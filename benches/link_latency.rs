//! Companion latency over loopback UDP (plain harness; prints its numbers):
//! `cargo bench --bench link_latency` (env MAVFTC_LAT_SECONDS, default 60).
//!
//! This process plays the autopilot on a std UDP socket: HEARTBEAT at 1 Hz, SERVO_OUTPUT_RAW
//! at 50 Hz and HIGHRES_IMU at 1 kHz (spin-paced), to `mavftc`'s companion loop (`rates`
//! mode) running on its own thread with its own single-threaded runtime, exactly as `mavftc
//! run` runs it. For every gyro sample the companion sends one SET_ATTITUDE_TARGET.
//!
//! Two figures are printed:
//! - **added latency, in process** (the figure): the companion's own histogram of the
//!   time from a datagram's `recv` returning to its setpoint's `send` returning
//!   ([`mavftc::link::run::RunSummary::setpoint_latency`]), over the whole run;
//! - **round trip** seen from here (our send → our receipt, setpoints paired to samples in
//!   order; the pairing is only trusted when no setpoint is missing), next to the round trip
//!   of a bare UDP echo thread as the baseline for what the kernel and scheduler add.
//!
//! Then the input rate is raised (2 s per step) to find the highest rate with no setpoint
//! missing, counting both at the socket and in the companion's own counters.

use mavftc::config::Config;
use mavftc::link::companion::OutputMode;
use mavftc::link::dialect::MavMessage;
use mavftc::link::frame::{encode, FrameParser};
use mavftc::link::mapping;
use mavftc::link::run::RunSummary;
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
///
/// This thread paces the sends by sleeping until each sample is due (samples that fall due
/// together go out back to back, so the average rate holds); a second thread blocks in `recv` (as an
/// autopilot's receive thread would) and timestamps every setpoint (or, with `echo`, every
/// datagram). Setpoints are paired with samples in order.
fn drive(
    sock: &UdpSocket,
    peer: &str,
    rate_hz: f64,
    secs: f64,
    echo: bool,
) -> (Vec<f64>, u64, u64) {
    // Drain what a previous run left in the socket, for a bounded time (the companion keeps
    // sending its reports, so "until the socket is quiet" may never come).
    sock.set_read_timeout(Some(Duration::from_millis(20)))
        .unwrap();
    let mut junk = [0u8; 4096];
    let drain_end = Instant::now() + Duration::from_millis(200);
    while Instant::now() < drain_end {
        let _ = sock.recv(&mut junk);
    }
    let n = (rate_hz * secs) as u64;
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let rx_sock = sock.try_clone().unwrap();
    rx_sock
        .set_read_timeout(Some(Duration::from_millis(50)))
        .unwrap();
    let rx_stop = stop.clone();
    let receiver = std::thread::spawn(move || {
        let mut parser = FrameParser::new();
        let mut buf = [0u8; 4096];
        let mut got: Vec<Instant> = Vec::with_capacity(n as usize + 16);
        while !rx_stop.load(std::sync::atomic::Ordering::Relaxed) {
            let Ok(len) = rx_sock.recv(&mut buf) else {
                continue;
            };
            let t = Instant::now();
            if echo {
                got.push(t);
                continue;
            }
            parser.push(&buf[..len]);
            while let Some((_, m, _)) = parser.next_frame() {
                if let MavMessage::SET_ATTITUDE_TARGET(_) = m {
                    got.push(t);
                }
            }
        }
        got
    });
    let hb = frame(&mapping::sitl_heartbeat(0, true), 0);
    let mut sent_at = Vec::with_capacity(n as usize);
    let period = Duration::from_secs_f64(1.0 / rate_hz);
    // Timestamps keep increasing across calls (the companion drops samples older than the last).
    let base_us = 1_000_000 + epoch().elapsed().as_micros() as u64;
    let mut next = Instant::now();
    let mut k = 0u64;
    while k < n {
        let now = Instant::now();
        if now < next {
            // Sleep, not spin: on a 2-core machine a spinning sender would take the core that
            // the receiver thread then steals from the companion when woken by its send.
            std::thread::sleep(next - now);
            continue;
        }
        let t_us = base_us + (k as f64 * 1e6 / rate_hz) as u64;
        if !echo && k % (rate_hz as u64).max(1) == 0 {
            let _ = sock.send_to(&hb, peer);
        }
        if !echo && k % ((rate_hz / 50.0) as u64).max(1) == 0 {
            let _ = sock.send_to(
                &frame(&mapping::servo_output_raw(t_us, &[1500; 16]), 1),
                peer,
            );
        }
        let g = frame(
            &mapping::highres_imu(t_us, &Vec3::new(0.01, 0.0, 0.0)),
            k as u8,
        );
        sent_at.push(Instant::now());
        let _ = sock.send_to(&g, peer);
        k += 1;
        next += period;
    }
    std::thread::sleep(Duration::from_millis(300));
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let got = receiver.join().unwrap();
    let lat = sent_at
        .iter()
        .zip(got.iter())
        .map(|(s, r)| r.saturating_duration_since(*s).as_secs_f64() * 1e6)
        .collect();
    (lat, n, got.len() as u64)
}

/// CPU time of the calling thread (s).
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid timespec; CLOCK_THREAD_CPUTIME_ID exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn epoch() -> Instant {
    static E: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
    *E.get_or_init(Instant::now)
}

struct Running {
    peer: String,
    stop: tokio::sync::oneshot::Sender<()>,
    done: std::thread::JoinHandle<(Option<RunSummary>, f64)>,
    started: Instant,
}

fn start_companion(poll_window_us: f64) -> Running {
    let port = UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let (stop, rx) = tokio::sync::oneshot::channel::<()>();
    let mut cfg = Config::default();
    cfg.companion.poll_window_us = poll_window_us;
    let done = std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        let addr = format!("udpin:127.0.0.1:{port}").parse().unwrap();
        let cpu0 = thread_cpu_s();
        let r = rt
            .block_on(mavftc::link::run::run_companion(
                &addr,
                Airframe::cao2019(),
                &cfg,
                OutputMode::Rates,
                None,
                async {
                    let _ = rx.await;
                },
            ))
            .ok();
        (r, thread_cpu_s() - cpu0)
    });
    std::thread::sleep(Duration::from_millis(200));
    Running {
        peer: format!("127.0.0.1:{port}"),
        stop,
        done,
        started: Instant::now(),
    }
}

impl Running {
    /// Stop the companion: its summary and the share of one core its thread used.
    fn finish(self) -> (RunSummary, f64) {
        let _ = self.stop.send(());
        let wall = self.started.elapsed().as_secs_f64();
        let (r, cpu) = self.done.join().expect("companion thread");
        (r.expect("companion run"), cpu / wall)
    }
}

/// Cost of the companion's work for one gyro datagram without any socket: parse the frame,
/// decode it, run `Companion::on_message` (observers, diagnosis, supervisor, FTC, allocation)
/// and encode the setpoint. Returns (median, p99) in µs over `n` samples.
fn sans_io_cost(n: usize) -> (f64, f64) {
    use mavftc::link::companion::Companion;
    let mut comp = Companion::new(Airframe::cao2019(), &Config::default(), OutputMode::Rates)
        .expect("companion");
    let mut out = Vec::with_capacity(64);
    let mut parser = FrameParser::new();
    let mut enc = Vec::with_capacity(512);
    let feed = |comp: &mut Companion,
                parser: &mut FrameParser,
                out: &mut Vec<MavMessage>,
                bytes: &[u8],
                now: f64| {
        parser.push(bytes);
        while let Some((h, msg, _)) = parser.next_frame() {
            if let Ok(inb) = mapping::decode(&msg) {
                comp.on_message(now, h.system_id as u8, h.component_id, &inb, out);
            }
        }
    };
    let hb = frame(&mapping::sitl_heartbeat(0, true), 0);
    feed(&mut comp, &mut parser, &mut out, &hb, 0.0);
    let mut times = Vec::with_capacity(n);
    for k in 0..(n + 2000) as u64 {
        let t_us = 1_000_000 + k * 1000;
        if k % 20 == 0 {
            let sv = frame(&mapping::servo_output_raw(t_us, &[1500; 16]), 1);
            feed(&mut comp, &mut parser, &mut out, &sv, t_us as f64 * 1e-6);
        }
        let g = frame(
            &mapping::highres_imu(t_us, &Vec3::new(0.01, 0.0, 0.0)),
            k as u8,
        );
        out.clear();
        let t = Instant::now();
        feed(&mut comp, &mut parser, &mut out, &g, t_us as f64 * 1e-6);
        for m in out.iter() {
            if matches!(m, MavMessage::SET_ATTITUDE_TARGET(_)) {
                enc.clear();
                encode(
                    MavHeader {
                        system_id: 1,
                        component_id: 191,
                        sequence: 0,
                    },
                    m,
                    &mut enc,
                );
            }
        }
        let dt = t.elapsed().as_secs_f64() * 1e6;
        if k >= 2000 {
            times.push(dt);
        }
    }
    (percentile(&mut times, 0.5), percentile(&mut times, 0.99))
}

/// The poll window (µs) of the second 1 kHz run (`companion.poll_window_us`).
const POLL_US: f64 = 200.0;

/// The 1 kHz run: print the companion's added latency and the round trip.
fn one_khz(secs: f64, poll_us: f64, b50: f64, b99: f64) {
    let c = start_companion(poll_us);
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    // Warm-up: heartbeat and a second of data.
    let _ = drive(&sock, &c.peer, 1000.0, 1.0, false);
    let (mut lat, sent, got) = drive(&sock, &c.peer, 1000.0, secs, false);
    let (summary, cpu) = c.finish();
    let l = summary.setpoint_latency;
    let how = if poll_us > 0.0 {
        format!("companion.poll_window_us = {poll_us:.0}")
    } else {
        "default config (no polling)".to_string()
    };
    println!(
        "--- {how}: companion thread used {:.1} % of one core",
        cpu * 100.0
    );
    println!(
        "added by the companion (datagram in → setpoint out, in process, {} setpoints incl. 1 s warm-up): p50 {:6.1} µs  p99 {:6.1} µs  p99.9 {:6.1} µs  max {:7.1} µs  (target p99 ≤ 50 µs)",
        l.count, l.p50_us, l.p99_us, l.p999_us, l.max_us
    );
    let r = summary.setpoint_ready_latency;
    println!(
        "  of which before the send call (parse, estimators, FTC, encode): p50 {:6.1} µs  p99 {:6.1} µs  p99.9 {:6.1} µs",
        r.p50_us, r.p99_us, r.p999_us
    );
    let (p50, p99, max) = (
        percentile(&mut lat, 0.5),
        percentile(&mut lat, 0.99),
        percentile(&mut lat, 1.0),
    );
    let paired = if got == sent {
        ""
    } else {
        " (setpoints missing: pairing by order is NOT reliable)"
    };
    println!("gyro → setpoint round trip seen by the autopilot side, 1 kHz for {secs:.0} s: p50 {p50:7.1} µs  p99 {p99:7.1} µs  max {max:7.1} µs; sent {sent}, setpoints {got}, missing {}{paired}", sent.saturating_sub(got));
    println!(
        "round trip − echo baseline: p50 {:7.1} µs  p99 {:7.1} µs",
        p50 - b50,
        p99 - b99
    );
    println!(
        "companion counters: gyro samples {}, setpoints sent {}, reports dropped {}, bad frames {}",
        summary.counters.gyro_samples,
        summary.counters.setpoints_sent,
        summary.reports_dropped,
        summary.frames.crc_errors + summary.frames.malformed + summary.frames.unknown_ids
    );
}

fn main() {
    let (c50, c99) = sans_io_cost(20_000);
    println!("companion work per gyro datagram without sockets (parse, decode, estimators, FTC, encode): p50 {c50:6.2} µs  p99 {c99:6.2} µs");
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
    println!(
        "UDP echo baseline round trip, 1 kHz for {:.0} s: p50 {b50:7.1} µs  p99 {b99:7.1} µs",
        secs.min(10.0)
    );

    for poll_us in [0.0, POLL_US] {
        one_khz(secs, poll_us, b50, b99);
    }
    let mut best = 0.0;
    for rate in [2000.0, 5000.0, 10_000.0, 20_000.0, 40_000.0] {
        let c = start_companion(0.0);
        let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
        let _ = drive(&sock, &c.peer, 1000.0, 0.5, false);
        let (_, sent, got) = drive(&sock, &c.peer, rate, 2.0, false);
        let (s, _) = c.finish();
        println!(
            "input {rate:6.0} Hz for 2 s: sent {sent}, setpoints received {got}, missing {}; companion p99 {:.1} µs",
            sent.saturating_sub(got),
            s.setpoint_latency.p99_us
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
