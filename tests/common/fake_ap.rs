//! A scripted autopilot over real loopback UDP: the built-in SITL's MAVLink face stepped by
//! the test (sans-IO), its telemetry packed into datagrams with a chosen header, a companion
//! (`mavftc run` logic, `udpin:`) in its own thread, and hooks to rewrite or add frames.
//!
//! By default the companion's commands go to the SITL face and its answers are dropped. With
//! an [`IntervalLimit`] set (`interval_limit`), the fake answers
//! SET_MESSAGE_INTERVAL as ArduPilot at a given loop rate does (DENIED and its STATUSTEXT
//! below the shortest interval, else the SITL face's own ACK, sent back) and streams at the
//! granted rate.

use mavftc::config::Config;
use mavftc::link::companion::OutputMode;
use mavftc::link::dialect::MavMessage;
use mavftc::link::frame::{encode, FrameParser};
use mavftc::link::mapping;
use mavftc::link::run::RunSummary;
use mavftc::link::sitl_face::{SitlAutopilot, SitlOptions};
use mavftc::link::transport::Address;
use mavftc::sitl::Airframe;
use mavlink_core::MavHeader;
use std::net::UdpSocket;
use std::time::{Duration, Instant};

/// The companion under test in its own thread.
pub struct CompanionUnderTest {
    pub port: u16,
    stop: tokio::sync::oneshot::Sender<()>,
    thread: std::thread::JoinHandle<RunSummary>,
}

impl CompanionUnderTest {
    pub fn start(cfg: Config, mode: OutputMode) -> Self {
        let port = super::free_udp_port();
        Self::start_at(format!("udpin:127.0.0.1:{port}"), port, cfg, mode)
    }

    /// The companion on `addr` (whose port is `port`), in its own thread until [`Self::stop`].
    pub fn start_at(addr: String, port: u16, cfg: Config, mode: OutputMode) -> Self {
        let (stop, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let thread = std::thread::spawn(move || {
            let rt = super::runtime();
            let addr: Address = addr.parse().unwrap();
            rt.block_on(mavftc::link::run::run_companion(
                &addr,
                Airframe::cao2019(),
                &cfg,
                mode,
                None,
                async {
                    let _ = stop_rx.await;
                },
            ))
            .unwrap()
        });
        std::thread::sleep(Duration::from_millis(150));
        Self { port, stop, thread }
    }

    pub fn stop(self) -> RunSummary {
        self.stop.send(()).unwrap();
        self.thread.join().unwrap()
    }
}

/// What came back from the companion.
#[derive(Debug, Default)]
pub struct Heard {
    pub setpoints: u64,
    pub ftc_status: u64,
    pub texts: Vec<String>,
}

/// ArduPilot's SET_MESSAGE_INTERVAL rule: an interval shorter than `min_interval_us` (µs;
/// floor(loop period µs / 800) ms, 25 ms at SCHED_LOOP_RATE 50) is answered DENIED with the
/// STATUSTEXT "Requested rate for message ID N too fast. Increase SCHED_LOOP_RATE"; others go
/// to the SITL face, whose answer (ACK, or DENIED for a message it does not stream) is sent
/// back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntervalLimit {
    pub min_interval_us: f64,
}

/// What an [`IntervalLimit`] did.
#[derive(Debug, Default, Clone)]
pub struct IntervalLog {
    /// (message id, interval µs, accepted) of each request, in order.
    pub requests: Vec<(u32, f64, bool)>,
}

/// The scripted autopilot: a SITL face, a socket and a sequence number.
pub struct FakeAutopilot {
    pub ap: SitlAutopilot,
    sock: UdpSocket,
    peer: String,
    seq: u8,
    parser: FrameParser,
    pub heard: Heard,
    /// Answer the companion's parameter requests (PARAM_VALUE back, as sys 1 comp 1).
    pub answer_params: bool,
    /// None (default): commands are not answered.
    pub interval_limit: Option<IntervalLimit>,
    pub intervals: IntervalLog,
}

impl FakeAutopilot {
    pub fn new(port: u16) -> Self {
        Self::with_options(port, SitlOptions::default())
    }

    /// With the SITL face's options (e.g. its default `stream_rate_hz`).
    pub fn with_options(port: u16, opts: SitlOptions) -> Self {
        let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
        sock.set_read_timeout(Some(Duration::from_millis(2)))
            .unwrap();
        Self {
            ap: SitlAutopilot::new(Airframe::cao2019(), opts),
            sock,
            peer: format!("127.0.0.1:{port}"),
            seq: 0,
            parser: FrameParser::new(),
            heard: Heard::default(),
            answer_params: true,
            interval_limit: None,
            intervals: IntervalLog::default(),
        }
    }

    /// Frames of `msgs` with header (`sys`, `comp`) appended to `buf`.
    pub fn frames(&mut self, sys: u8, comp: u8, msgs: &[MavMessage], buf: &mut Vec<u8>) {
        for m in msgs {
            let h = MavHeader {
                system_id: sys as u32,
                component_id: comp,
                sequence: self.seq,
            };
            self.seq = self.seq.wrapping_add(1);
            encode(h, m, buf);
        }
    }

    /// One datagram of `msgs` from (`sys`, `comp`).
    pub fn send(&mut self, sys: u8, comp: u8, msgs: &[MavMessage]) {
        let mut buf = Vec::new();
        self.frames(sys, comp, msgs, &mut buf);
        self.sock.send_to(&buf, &self.peer).unwrap();
    }

    /// Read what the companion sent until `n` more setpoints came or `timeout` passed; the
    /// setpoints go to the SITL face.
    /// Hear whatever comes for `d`, however many setpoints.
    pub fn listen_for(&mut self, d: Duration) {
        let until = Instant::now() + d;
        while Instant::now() < until {
            self.hear(1_000_000, until.saturating_duration_since(Instant::now()));
        }
    }

    pub fn hear(&mut self, n: u64, timeout: Duration) {
        let until = Instant::now() + timeout;
        let want = self.heard.setpoints + n;
        let mut buf = [0u8; 65536];
        while self.heard.setpoints < want && Instant::now() < until {
            let Ok(len) = self.sock.recv(&mut buf) else {
                continue;
            };
            self.parser.push(&buf[..len]);
            while let Some((_, m, _)) = self.parser.next_frame() {
                match &m {
                    MavMessage::SET_ATTITUDE_TARGET(_) => self.heard.setpoints += 1,
                    MavMessage::FTC_STATUS(_) => self.heard.ftc_status += 1,
                    MavMessage::STATUSTEXT(t) => self
                        .heard
                        .texts
                        .push(t.text.to_str().unwrap_or("").to_string()),
                    _ => {}
                }
                if let Ok(inb) = mapping::decode(&m) {
                    let mut out = Vec::new();
                    self.answer(&inb, &mut out);
                    out.retain(|m| self.answer_params && matches!(m, MavMessage::PARAM_VALUE(_)));
                    if !out.is_empty() {
                        self.send(1, 1, &out);
                    }
                }
            }
        }
    }

    /// A decoded message to the SITL face; with an [`IntervalLimit`], SET_MESSAGE_INTERVAL
    /// is judged first and the answers are sent back.
    fn answer(&mut self, inb: &mapping::Inbound, out: &mut Vec<MavMessage>) {
        let Some(limit) = self.interval_limit else {
            return self.ap.on_message(inb, out);
        };
        let interval = match inb {
            mapping::Inbound::Command {
                command, params, ..
            } if *command == mapping::ids::CMD_SET_MESSAGE_INTERVAL => {
                Some((params[0] as u32, params[1] as f64))
            }
            _ => None,
        };
        match interval {
            Some((id, us)) if us > 0.0 && us < limit.min_interval_us => {
                self.intervals.requests.push((id, us, false));
                let text = format!(
                    "Requested rate for message ID {id} too fast. Increase SCHED_LOOP_RATE"
                );
                out.push(mapping::status_text(4, &text));
                let cmd = mapping::ids::CMD_SET_MESSAGE_INTERVAL;
                out.extend(mapping::command_ack(
                    cmd,
                    mapping::ids::RESULT_DENIED,
                    (0, 0),
                ));
            }
            Some((id, us)) => {
                self.ap.on_message(inb, out);
                let ok = out.iter().any(|m| {
                    matches!(m, MavMessage::COMMAND_ACK(a) if a.result as u8 == mapping::ids::RESULT_ACCEPTED)
                });
                self.intervals.requests.push((id, us, ok));
            }
            None => {
                self.ap.on_message(inb, out);
                return;
            }
        }
        let msgs = std::mem::take(out);
        self.send(1, 1, &msgs);
    }

    /// Fly `sim_s` of simulated time as system 1 component 1, `imu_per_datagram` IMU samples
    /// packed to a datagram, waiting for their setpoints (rates mode) before going on.
    /// `edit(t_s, msgs, extra)` may rewrite the SITL's messages and append frames of its own
    /// (sys, comp, message). Returns the IMU samples sent.
    pub fn fly(
        &mut self,
        sim_s: f64,
        imu_per_datagram: u64,
        mut edit: impl FnMut(f64, &mut Vec<MavMessage>, &mut Vec<(u8, u8, MavMessage)>),
    ) -> u64 {
        let (mut sent, mut pending) = (0u64, 0u64);
        let (mut msgs, mut extra, mut buf) = (Vec::new(), Vec::new(), Vec::new());
        while self.ap.t_s() < sim_s {
            let mut out = Vec::new();
            self.ap.step(&mut out);
            if self.ap.streams_due(&mut out) {
                pending += 1;
            }
            msgs.extend(out);
            if pending < imu_per_datagram {
                continue;
            }
            edit(self.ap.t_s(), &mut msgs, &mut extra);
            self.frames(1, 1, &msgs, &mut buf);
            for (s, c, m) in extra.drain(..) {
                self.frames(s, c, &[m], &mut buf);
            }
            self.sock.send_to(&buf, &self.peer).unwrap();
            buf.clear();
            msgs.clear();
            sent += pending;
            self.hear(pending, Duration::from_millis(500));
            pending = 0;
        }
        sent
    }
}

impl FakeAutopilot {
    /// Send `bytes` as one datagram, as they are.
    pub fn send_raw(&self, bytes: &[u8]) {
        self.sock.send_to(bytes, &self.peer).unwrap();
    }

    /// One datagram from the companion, if one comes within the socket's read timeout (2 ms).
    pub fn recv_raw(&self, buf: &mut [u8]) -> Option<usize> {
        self.sock.recv(buf).ok()
    }
}
