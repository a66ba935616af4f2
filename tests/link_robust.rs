//! A link that garbage and lost connections cannot break (issue 14, items 1, 2 and their part
//! of 6), over real loopback sockets:
//!
//! - the swallow case: a 10-byte datagram holding a v2 header of unknown id 12345 (len 32)
//!   before each valid HIGHRES_IMU; every sample is answered in rates mode;
//! - half of the datagrams random garbage beside a clean 250 Hz gyro stream; every clean
//!   sample is answered;
//! - `mavftc run --connect tcpout:` against a scripted TCP autopilot that closes (FIN),
//!   resets (RST) and restarts its server: the companion reconnects within 2 s each time,
//!   reports again, and stays under 5 % of a core while disconnected (from /proc/<pid>/stat);
//! - a fuzz test of the framer (`proptest`): clean frames, frames with random field values
//!   (valid CRC), random bytes, mutated and cut frames, pushed as a stream split at random
//!   points and as datagrams; never panics, no clean frame lost (but for a CRC-16 collision on
//!   garbage, counted and printed), counters add up, and every decoded frame goes through the
//!   mapping and a companion. Cases: 2000 by default; `MAVFTC_FUZZ_CASES=<n>` for a long run
//!   (e.g. `MAVFTC_FUZZ_CASES=500000 cargo test --release --test link_robust fuzz -- --nocapture`,
//!   about 10⁷ frames). The test prints the frames, the losses, the time and the RSS.

mod common;

use common::{free_tcp_port, free_udp_port};
use mavftc::config::Config;
use mavftc::link::companion::{Companion, OutputMode};
use mavftc::link::dialect::*;
use mavftc::link::frame::{encode, FrameParser, Framing};
use mavftc::link::mapping;
use mavftc::link::run::RunSummary;
use mavftc::link::transport::Address;
use mavftc::sitl::Vec3;
use mavlink_core::{MavHeader, MavlinkVersion, Message, MessageData};
use std::net::UdpSocket;
use std::time::{Duration, Instant};

fn frame_of(m: &MavMessage, seq: u8) -> Vec<u8> {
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

/// A companion in rates mode on `udpin`, fed `n` HIGHRES_IMU at 250 Hz; `extra(k)` gives the
/// datagrams sent before sample `k`. Returns (setpoints received, the run summary).
fn fly_rates(n: u64, mut extra: impl FnMut(u64) -> Vec<Vec<u8>>) -> (u64, RunSummary) {
    let port = free_udp_port();
    let companion = common::fake_ap::CompanionUnderTest::start_at(
        format!("udpin:127.0.0.1:{port}"),
        port,
        Config::default(),
        OutputMode::Rates,
    );
    std::thread::sleep(Duration::from_millis(50));
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    let peer = format!("127.0.0.1:{port}");
    sock.set_read_timeout(Some(Duration::from_millis(1)))
        .unwrap();
    sock.send_to(&frame_of(&mapping::sitl_heartbeat(0, true), 0), &peer)
        .unwrap();
    let servo = mapping::servo_output_raw(1_000, &[1500; 16]);
    sock.send_to(&frame_of(&servo, 1), &peer).unwrap();
    let mut parser = FrameParser::with_framing(Framing::Datagram);
    let mut buf = [0u8; 4096];
    let mut setpoints = 0u64;
    let mut read_until = |until: Instant, setpoints: &mut u64| loop {
        if let Ok(len) = sock.recv(&mut buf) {
            parser.push(&buf[..len]);
            while let Some((_, m, _)) = parser.next_frame() {
                *setpoints += matches!(m, MavMessage::SET_ATTITUDE_TARGET(_)) as u64;
            }
        }
        if Instant::now() >= until {
            break;
        }
    };
    let start = Instant::now();
    for k in 0..n {
        read_until(start + Duration::from_micros(k * 4000), &mut setpoints);
        for d in extra(k) {
            sock.send_to(&d, &peer).unwrap();
        }
        let imu = mapping::highres_imu(10_000 + k * 4000, &Vec3::new(0.01, 0.0, 0.0));
        sock.send_to(&frame_of(&imu, k as u8), &peer).unwrap();
    }
    read_until(Instant::now() + Duration::from_millis(300), &mut setpoints);
    (setpoints, companion.stop())
}

#[test]
fn an_unknown_header_datagram_never_swallows_the_next_sample() {
    // FD, len 32, flags 0 0, seq, sys 1, comp 1, id 12345 = 0x003039.
    let bad = vec![0xFD, 32, 0, 0, 0, 1, 1, 0x39, 0x30, 0x00];
    let (setpoints, s) = fly_rates(200, |_| vec![bad.clone()]);
    println!(
        "swallow case: {setpoints} of 200 IMU samples answered; gyro samples {}, setpoints sent {}; frames {:?}",
        s.counters.gyro_samples, s.counters.setpoints_sent, s.frames
    );
    assert_eq!(s.counters.gyro_samples, 200);
    assert_eq!(s.counters.setpoints_sent, 200);
    assert_eq!(setpoints, 200);
    assert_eq!(s.frames.unknown_ids, 200);
}

#[test]
fn half_the_datagrams_garbage_every_clean_sample_answered() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(14);
    let n = 500;
    let mut garbage = 0u64;
    let (setpoints, s) = fly_rates(n, |_| {
        if rng.gen_bool(0.5) {
            garbage += 1;
            let len = rng.gen_range(1..=300);
            let mut d: Vec<u8> = (0..len).map(|_| rng.gen()).collect();
            // Often start on a start byte, as a damaged frame would.
            if rng.gen_bool(0.5) {
                d[0] = if rng.gen_bool(0.5) { 0xFD } else { 0xFE };
            }
            vec![d]
        } else {
            vec![]
        }
    });
    let f = &s.frames;
    println!(
        "50/50 garbage: {garbage} garbage datagrams, {setpoints} of {n} clean samples answered; gyro samples {}; CRC {} unknown id {} bad flags {} cut {} malformed {} skipped {} of {} bytes",
        s.counters.gyro_samples, f.crc_errors, f.unknown_ids, f.bad_flags, f.truncated, f.malformed, f.bytes_skipped, f.bytes_in
    );
    assert_eq!(s.counters.gyro_samples, n);
    assert_eq!(setpoints, n);
}

/// Resident set size of this process (kB), from /proc/self/status.
fn rss_kb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

/// A companion fed every decoded fuzz frame (one for the whole fuzz run).
fn fuzz_companion() -> Companion {
    Companion::new(
        mavftc::sitl::Airframe::cao2019(),
        &Config::default(),
        OutputMode::Rates,
    )
    .unwrap()
}

/// (id, CRC_EXTRA, full payload length) of messages the companion reads.
fn field_messages() -> Vec<(u32, u8, usize)> {
    macro_rules! m {
        ($($t:ty),*) => { vec![$((<$t>::ID, <$t>::EXTRA_CRC, <$t>::ENCODED_LEN)),*] };
    }
    m!(
        HEARTBEAT_DATA,
        HIGHRES_IMU_DATA,
        SCALED_IMU_DATA,
        ATTITUDE_DATA,
        SERVO_OUTPUT_RAW_DATA,
        ATTITUDE_TARGET_DATA,
        COMMAND_ACK_DATA,
        COMMAND_LONG_DATA,
        STATUSTEXT_DATA,
        NAMED_VALUE_FLOAT_DATA,
        PARAM_SET_DATA,
        SET_ATTITUDE_TARGET_DATA,
        FTC_STATUS_DATA
    )
}

/// A v2 frame of message `id` with this payload and a correct CRC.
fn v2_frame(id: u32, extra: u8, payload: &[u8], seq: u8) -> Vec<u8> {
    let idb = id.to_le_bytes();
    let mut f = vec![
        0xFD,
        payload.len() as u8,
        0,
        0,
        seq,
        1,
        1,
        idb[0],
        idb[1],
        idb[2],
    ];
    f.extend_from_slice(payload);
    let crc = mavlink_core::calculate_crc(&f[1..], extra);
    f.extend_from_slice(&crc.to_le_bytes());
    f
}

/// Whether `payload` decodes as message `id` (else the parser counts it malformed).
fn decodes(id: u32, payload: &[u8]) -> bool {
    MavMessage::parse(MavlinkVersion::V2, id, payload).is_ok()
}

/// One piece of fuzz input.
#[derive(Debug, Clone)]
enum Unit {
    /// A frame of one of the sample messages, untouched.
    Clean(usize, u8),
    /// Random field values in a frame with a good CRC (message index, payload).
    Fields(usize, Vec<u8>),
    /// Random bytes (start bytes included).
    Garbage(Vec<u8>),
    /// A sample frame with one byte changed (index, position, non-zero xor).
    Mutated(usize, usize, u8),
    /// A sample frame cut short (index, bytes kept).
    Cut(usize, usize),
}

/// A fuzz case: the pieces, the stream's split points, and where datagrams start.
#[derive(Debug, Clone)]
struct Case {
    units: Vec<Unit>,
    splits: Vec<usize>,
    new_datagram: Vec<bool>,
}

fn samples() -> Vec<MavMessage> {
    vec![
        mapping::sitl_heartbeat(0, true),
        mapping::highres_imu(123_456, &Vec3::new(0.1, -0.2, 0.3)),
        mapping::servo_output_raw(1_000, &[1500; 16]),
        mapping::status_text(4, "fuzz"),
        mapping::companion_heartbeat(),
    ]
}

fn case_strategy(n_fields: usize) -> impl proptest::strategy::Strategy<Value = Case> {
    use proptest::prelude::*;
    let n_samples = samples().len();
    let unit = prop_oneof![
        3 => (0..n_samples, any::<u8>()).prop_map(|(i, s)| Unit::Clean(i, s)),
        3 => (0..n_fields, proptest::collection::vec(any::<u8>(), 0..=255))
            .prop_map(|(i, p)| Unit::Fields(i, p)),
        2 => proptest::collection::vec(any::<u8>(), 0..64).prop_map(Unit::Garbage),
        2 => (0..n_samples, 0..400usize, 1..=255u8).prop_map(|(i, a, x)| Unit::Mutated(i, a, x)),
        1 => (0..n_samples, 0..400usize).prop_map(|(i, k)| Unit::Cut(i, k)),
    ];
    (
        proptest::collection::vec(unit, 1..24),
        proptest::collection::vec(0..2000usize, 0..8),
        proptest::collection::vec(any::<bool>(), 24),
    )
        .prop_map(|(units, splits, new_datagram)| Case {
            units,
            splits,
            new_datagram,
        })
}

/// What the fuzz run saw, over all cases.
#[derive(Debug, Default)]
struct Tally {
    cases: u64,
    frames_generated: u64,
    good_expected: u64,
    good_returned: u64,
    lost: u64,
    spurious: u64,
    bytes: u64,
    slowest_case_s: f64,
}

/// The bytes of each unit, and the frames that must come back (good CRC, decodable).
fn build(case: &Case, fields: &[(u32, u8, usize)]) -> (Vec<Vec<u8>>, Vec<Option<Vec<u8>>>) {
    let samples = samples();
    let mut bytes = Vec::new();
    let mut expect = Vec::new();
    for u in &case.units {
        let (b, good) = match u {
            Unit::Clean(i, s) => {
                let f = frame_of(&samples[*i], *s);
                (f.clone(), Some(f))
            }
            Unit::Fields(i, p) => {
                let (id, extra, len) = fields[*i];
                let p = &p[..p.len().min(len)];
                let f = v2_frame(id, extra, p, 9);
                let ok = decodes(id, p);
                (f.clone(), ok.then_some(f))
            }
            Unit::Garbage(g) => (g.clone(), None),
            Unit::Mutated(i, at, x) => {
                let mut f = frame_of(&samples[*i], 3);
                let at = at % f.len();
                f[at] ^= x;
                (f, None)
            }
            Unit::Cut(i, k) => {
                let f = frame_of(&samples[*i], 5);
                let k = k % f.len();
                (f[..k].to_vec(), None)
            }
        };
        bytes.push(b);
        expect.push(good);
    }
    (bytes, expect)
}

/// Match the returned frames against the expected ones in order: (lost, spurious).
fn compare(got: &[Vec<u8>], expect: &[Vec<u8>]) -> (u64, u64) {
    let (mut i, mut lost, mut spurious) = (0usize, 0u64, 0u64);
    for g in got {
        match expect[i..].iter().position(|e| e == g) {
            Some(j) => {
                lost += j as u64;
                i += j + 1;
            }
            None => spurious += 1,
        }
    }
    (lost + (expect.len() - i) as u64, spurious)
}

/// Parse `pushes` with `framing`; every returned frame goes through the mapping and `comp`.
fn parse_all(
    framing: Framing,
    pushes: &[&[u8]],
    comp: &mut Companion,
    now: &mut f64,
) -> (Vec<Vec<u8>>, FrameParser) {
    let mut p = FrameParser::with_framing(framing);
    let mut got = Vec::new();
    let mut out = Vec::new();
    for d in pushes {
        p.push(d);
        while let Some((h, msg, _)) = p.next_frame() {
            got.push(p.last_frame().to_vec());
            *now += 1e-3;
            let (sys, c) = (h.system_id as u8, h.component_id);
            if let Ok(inb) = mapping::decode(&msg) {
                comp.on_message(*now, sys, c, &inb, &mut out);
            }
            let _ = mapping::attitude_rates(&msg);
            out.clear();
        }
        if framing == Framing::Datagram {
            assert_eq!(p.buffered(), 0, "a datagram is parsed whole");
        }
    }
    comp.on_tick(*now, &mut out);
    let s = &p.stats;
    let total: u64 = pushes.iter().map(|d| d.len() as u64).sum();
    assert_eq!(s.bytes_in, total);
    assert_eq!(
        s.bytes_in,
        s.bytes_framed + s.bytes_skipped + p.buffered() as u64,
        "{s:?}"
    );
    assert_eq!(s.frames_ok, got.len() as u64);
    (got, p)
}

/// One case, as a stream split at random points and as datagrams.
fn run_case(
    case: &Case,
    fields: &[(u32, u8, usize)],
    comp: &mut Companion,
    now: &mut f64,
    t: &mut Tally,
) {
    let started = Instant::now();
    let (units, expect) = build(case, fields);
    // A stream ends with a flush: as many bytes as a frame can have, none a start byte, so
    // that a cut frame's candidate is decided (on a live link the next bytes do this).
    let mut stream: Vec<u8> = units.concat();
    stream.extend([0u8; mavftc::link::frame::MAX_FRAME]);
    let mut cuts: Vec<usize> = case.splits.iter().map(|&s| s.min(stream.len())).collect();
    cuts.sort_unstable();
    let mut pieces: Vec<&[u8]> = Vec::new();
    let mut from = 0;
    for c in cuts.into_iter().chain([stream.len()]) {
        pieces.push(&stream[from..c]);
        from = c;
    }
    let good: Vec<Vec<u8>> = expect.iter().flatten().cloned().collect();
    let (got, _) = parse_all(Framing::Stream, &pieces, comp, now);
    let (whole, _) = parse_all(Framing::Stream, &[&stream], comp, now);
    assert_eq!(
        got, whole,
        "a stream's frames do not depend on how it is split"
    );
    let (lost, spurious) = compare(&got, &good);
    // Datagrams: units grouped, a new datagram where the case says so.
    let mut datagrams: Vec<Vec<u8>> = Vec::new();
    for (k, u) in units.iter().enumerate() {
        if datagrams.is_empty() || case.new_datagram[k % case.new_datagram.len()] {
            datagrams.push(Vec::new());
        }
        datagrams
            .last_mut()
            .expect("one pushed")
            .extend_from_slice(u);
    }
    let refs: Vec<&[u8]> = datagrams.iter().map(|d| d.as_slice()).collect();
    let (got_d, _) = parse_all(Framing::Datagram, &refs, comp, now);
    let (lost_d, spurious_d) = compare(&got_d, &good);
    t.cases += 1;
    // Three parses per case: the split stream, the whole stream, the datagrams.
    t.frames_generated += 3 * case
        .units
        .iter()
        .filter(|u| !matches!(u, Unit::Garbage(_)))
        .count() as u64;
    t.good_expected += 2 * good.len() as u64;
    t.good_returned += (got.len() + got_d.len()) as u64 - spurious - spurious_d;
    t.lost += lost + lost_d;
    t.spurious += spurious + spurious_d;
    t.bytes += 2 * stream.len() as u64;
    t.slowest_case_s = t.slowest_case_s.max(started.elapsed().as_secs_f64());
    if spurious + spurious_d == 0 {
        assert_eq!((lost, lost_d), (0, 0), "clean frames lost in {case:?}");
    }
}

#[test]
fn fuzz_the_framer_mapping_and_companion() {
    use proptest::test_runner::{Config as PtConfig, TestRunner};
    let cases: u32 = std::env::var("MAVFTC_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2000);
    let fields = field_messages();
    // Seeded (MAVFTC_FUZZ_SEED, default 1): a CI run is reproducible; the long mode can be
    // rerun with other seeds.
    let seed: u64 = std::env::var("MAVFTC_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let mut seed_bytes = [0u8; 32];
    seed_bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let rng = proptest::test_runner::TestRng::from_seed(
        proptest::test_runner::RngAlgorithm::ChaCha,
        &seed_bytes,
    );
    let config = PtConfig {
        cases,
        failure_persistence: None,
        ..PtConfig::default()
    };
    let mut runner = TestRunner::new_with_rng(config, rng);
    println!("fuzz: seed {seed} (MAVFTC_FUZZ_SEED), {cases} cases (MAVFTC_FUZZ_CASES)");
    let state = std::cell::RefCell::new((fuzz_companion(), 0.0f64, Tally::default()));
    let rss0 = rss_kb();
    let rss_warm = std::cell::Cell::new(0u64);
    // The companion's event log (capped) is the one store the fuzz can fill: printed beside RSS.
    let events_warm = std::cell::Cell::new(0usize);
    let t0 = Instant::now();
    let r = runner.run(&case_strategy(fields.len()), |case| {
        let mut st = state.borrow_mut();
        let (comp, now, tally) = &mut *st;
        run_case(&case, &fields, comp, now, tally);
        if tally.cases == (cases as u64 / 10).max(1) {
            rss_warm.set(rss_kb());
            events_warm.set(comp.events().len());
        }
        Ok(())
    });
    let (comp_end, _, t) = &*state.borrow();
    println!(
        "fuzz: companion event log {} entries after 10 % of the cases, {} at the end",
        events_warm.get(),
        comp_end.events().len()
    );
    let rss_warm = rss_warm.get();
    let rss1 = rss_kb();
    println!(
        "fuzz: {} cases, {} frames fed to the parser (3 parses per case; {} with a good CRC expected back, {} returned), {} MB pushed, {:.1} s (slowest case {:.1} ms)",
        t.cases, t.frames_generated, t.good_expected, t.good_returned, t.bytes as f64 / 1e6,
        t0.elapsed().as_secs_f64(), t.slowest_case_s * 1e3
    );
    println!(
        "fuzz: clean frames lost {} (only beside a CRC-16 collision: spurious frames accepted {}); RSS {} kB at start, {} kB after 10 % of the cases, {} kB at the end",
        t.lost, t.spurious, rss0, rss_warm, rss1
    );
    r.unwrap();
    // A spurious frame (garbage passing the CRC-16) can hide at most the frames it overlaps.
    assert!(t.lost <= 16 * t.spurious, "{t:?}");
    assert!(t.spurious * 1000 <= t.frames_generated.max(1000), "{t:?}");
    assert!(
        rss1 <= rss_warm + 32 * 1024,
        "RSS grew from {rss_warm} to {rss1} kB"
    );
}

/// What the scripted TCP autopilot saw from the companion on one connection.
#[derive(Debug, Default)]
struct Seen {
    ftc_status: u64,
    link_back: u64,
}

/// The scripted autopilot on one accepted connection: HEARTBEAT every 200 ms, HIGHRES_IMU and
/// SERVO_OUTPUT_RAW every 10 ms (timestamps from `clock_us`, continuing across connections),
/// reading what the companion sends, until `done(seen)` or `limit`.
fn serve(
    conn: &mut std::net::TcpStream,
    clock_us: &mut u64,
    limit: Duration,
    done: impl Fn(&Seen) -> bool,
) -> Seen {
    use std::io::{Read, Write};
    conn.set_read_timeout(Some(Duration::from_millis(2)))
        .unwrap();
    let mut parser = FrameParser::new();
    let mut seen = Seen::default();
    let mut buf = [0u8; 4096];
    let start = Instant::now();
    let (mut next_hb, mut next_imu) = (start, start);
    let mut seq = 0u8;
    while start.elapsed() < limit && !done(&seen) {
        let now = Instant::now();
        let mut out = Vec::new();
        if now >= next_hb {
            out.extend(frame_of(&mapping::sitl_heartbeat(0, true), seq));
            next_hb += Duration::from_millis(200);
        }
        if now >= next_imu {
            *clock_us += 10_000;
            let imu = mapping::highres_imu(*clock_us, &Vec3::new(0.01, 0.0, 0.0));
            out.extend(frame_of(&imu, seq));
            let servo = mapping::servo_output_raw(*clock_us, &[1500; 16]);
            out.extend(frame_of(&servo, seq));
            next_imu += Duration::from_millis(10);
        }
        seq = seq.wrapping_add(1);
        if !out.is_empty() && conn.write_all(&out).is_err() {
            break;
        }
        match conn.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => parser.push(&buf[..n]),
            Err(_) => {}
        }
        while let Some((_, m, _)) = parser.next_frame() {
            match &m {
                MavMessage::FTC_STATUS(_) => seen.ftc_status += 1,
                MavMessage::STATUSTEXT(_) => {
                    if let Ok(mapping::Inbound::StatusText { text, .. }) = mapping::decode(&m) {
                        seen.link_back += text.contains("link back") as u64;
                    }
                }
                _ => {}
            }
        }
    }
    seen
}

/// Accept the companion's next connection within `limit`; the wait (s).
fn accept_within(l: &std::net::TcpListener, limit: Duration) -> (std::net::TcpStream, f64) {
    l.set_nonblocking(true).unwrap();
    let t0 = Instant::now();
    loop {
        match l.accept() {
            Ok((s, _)) => {
                s.set_nonblocking(false).unwrap();
                return (s, t0.elapsed().as_secs_f64());
            }
            Err(_) if t0.elapsed() < limit => std::thread::sleep(Duration::from_millis(5)),
            Err(e) => panic!("the companion did not reconnect within {limit:?}: {e}"),
        }
    }
}

/// CPU time (user + system) of process `pid` so far (s), from /proc/<pid>/stat.
fn cpu_s(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
    // Fields after the command name (which is in parentheses): utime and stime are the 12th
    // and 13th of those.
    let rest = &stat[stat.rfind(')').unwrap() + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap();
    // SAFETY: sysconf has no preconditions.
    ticks / unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64
}

/// Close with a reset (SO_LINGER 0) instead of a FIN.
fn reset(conn: std::net::TcpStream) {
    use std::os::fd::AsRawFd;
    let l = libc::linger {
        l_onoff: 1,
        l_linger: 0,
    };
    // SAFETY: a valid socket and a valid linger struct of the given size.
    let r = unsafe {
        libc::setsockopt(
            conn.as_raw_fd(),
            libc::SOL_SOCKET,
            libc::SO_LINGER,
            &l as *const libc::linger as *const libc::c_void,
            std::mem::size_of::<libc::linger>() as libc::socklen_t,
        )
    };
    assert_eq!(r, 0);
    drop(conn);
}

#[test]
fn tcp_reconnects_after_fin_rst_and_a_server_restart() {
    let port = free_tcp_port();
    let addr = format!("127.0.0.1:{port}");
    let mut listener = std::net::TcpListener::bind(&addr).unwrap();
    let dir = common::scratch_dir("link-robust-tcp");
    let log = std::fs::File::create(dir.join("companion.log")).unwrap();
    let mut child = common::mavftc()
        .args([
            "run",
            "--connect",
            &format!("tcpout:{addr}"),
            "--mode",
            "monitor",
        ])
        .stderr(log)
        .spawn()
        .unwrap();
    let pid = child.id();
    let mut clock_us = 1_000_000u64;
    let long = Duration::from_secs(10);
    let (mut conn, _) = accept_within(&listener, long);
    let first = serve(&mut conn, &mut clock_us, long, |s| s.ftc_status >= 5);
    println!("connected: {first:?}");
    assert!(first.ftc_status >= 5, "{first:?}");
    let mut waits = Vec::new();
    for how in ["FIN", "RST", "server restart"] {
        match how {
            "FIN" => {
                conn.shutdown(std::net::Shutdown::Both).unwrap();
                drop(conn);
            }
            "RST" => reset(conn),
            _ => {
                drop(conn);
                drop(listener);
                // Down for 2.5 s: the companion's CPU meanwhile.
                std::thread::sleep(Duration::from_millis(300));
                let (c0, t0) = (cpu_s(pid), Instant::now());
                std::thread::sleep(Duration::from_millis(2200));
                let cpu = (cpu_s(pid) - c0) / t0.elapsed().as_secs_f64();
                println!(
                    "CPU of the companion while disconnected: {:.2} % of a core over {:.1} s",
                    cpu * 100.0,
                    t0.elapsed().as_secs_f64()
                );
                assert!(
                    cpu < 0.05,
                    "{:.1} % of a core while disconnected",
                    cpu * 100.0
                );
                listener = std::net::TcpListener::bind(&addr).unwrap();
            }
        }
        let (c, wait) = accept_within(&listener, Duration::from_secs(2));
        conn = c;
        let seen = serve(&mut conn, &mut clock_us, long, |s| {
            s.ftc_status >= 5 && s.link_back >= 1
        });
        println!("after {how}: reconnected in {wait:.3} s; then {seen:?}");
        assert!(
            seen.ftc_status >= 5 && seen.link_back >= 1,
            "after {how}: {seen:?}"
        );
        waits.push(wait);
    }
    // SAFETY: signalling our own child.
    unsafe { libc::kill(pid as i32, libc::SIGINT) };
    let status = child.wait().unwrap();
    let text = std::fs::read_to_string(dir.join("companion.log")).unwrap();
    let link_line = text
        .lines()
        .find(|l| l.contains("link: lost"))
        .unwrap_or("")
        .to_string();
    println!("companion summary: {}", link_line.trim());
    assert!(status.success(), "{text}");
    assert!(link_line.contains("lost 3 | restored 3"), "{text}");
    println!("reconnection waits (s): {waits:?}");
}

/// A `tcpin` link serves its next client after one leaves, and says so by its events.
#[tokio::test]
async fn tcpin_accepts_the_next_client_after_one_leaves() {
    use mavftc::link::transport::{Link, LinkEvent};
    use tokio::io::AsyncWriteExt;
    let port = free_tcp_port();
    let a: Address = format!("tcpin:127.0.0.1:{port}").parse().unwrap();
    let mut server = Link::open(&a).await.unwrap();
    let hb = frame_of(&mapping::sitl_heartbeat(0, true), 0);
    let mut buf = vec![0u8; 4096];
    for client in 0..3 {
        let mut c = tokio::net::TcpStream::connect(("127.0.0.1", port))
            .await
            .unwrap();
        c.write_all(&hb).await.unwrap();
        let n = tokio::time::timeout(Duration::from_secs(5), server.recv(&mut buf))
            .await
            .expect("the server takes the client")
            .unwrap();
        assert_eq!(&buf[..n], &hb[..], "client {client}");
        if client > 0 {
            assert!(matches!(
                server.take_event(),
                Some(LinkEvent::Restored { .. })
            ));
        }
        drop(c);
        // The close is seen by the next receive, which then accepts the next client.
        let pending = tokio::time::timeout(Duration::from_millis(200), server.recv(&mut buf)).await;
        assert!(pending.is_err(), "nothing to read until the next client");
        assert!(matches!(server.take_event(), Some(LinkEvent::Lost { .. })));
    }
    let s = server.stats();
    println!("tcpin: {s:?}");
    assert_eq!((s.disconnects, s.reconnects), (3, 2));
}

/// Found by the long fuzz mode: garbage whose v1 candidate (len 62, id 62) passes the CRC-16
/// over 70 bytes that include a clean frame, but whose payload does not decode. Its length
/// must not be trusted: the clean frame inside it is still returned.
#[test]
fn a_crc_collision_that_does_not_decode_hides_no_frame() {
    let case = Case {
        units: vec![
            Unit::Garbage(vec![254, 62, 79, 231, 191]),
            Unit::Garbage(vec![124, 110, 239, 119, 131, 50, 252, 150]),
            Unit::Garbage(vec![
                189, 178, 176, 10, 188, 62, 162, 171, 161, 20, 88, 50, 16, 253, 34, 150, 102, 200,
                42, 201, 171, 254, 86, 80, 168, 48, 191, 6, 12, 232, 108, 122, 99, 38,
            ]),
            Unit::Clean(4, 60),
            Unit::Garbage(vec![7, 9]),
        ],
        splits: vec![],
        new_datagram: vec![false; 24],
    };
    let fields = field_messages();
    let (mut comp, mut now, mut tally) = (fuzz_companion(), 0.0, Tally::default());
    run_case(&case, &fields, &mut comp, &mut now, &mut tally);
    assert_eq!((tally.lost, tally.spurious), (0, 0), "{tally:?}");
}
