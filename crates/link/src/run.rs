//! The async edge loops: read bytes → frames → domain messages → a sans-IO core → frames
//! out. One task, `tokio::select!` over the link, a 100 Hz tick and the shutdown signal.
//!
//! The companion loop gives the setpoint path priority: what a datagram produces for the
//! vehicle (`SET_ATTITUDE_TARGET`, `COMMAND_LONG`, in the order produced) is sent before
//! anything else, straight after that datagram is processed; every other output (reports, STATUSTEXT, commands) waits in a bounded queue and goes out one
//! message per loop turn when no input is pending (`biased` select: input first). The time
//! from a datagram's `recv` returning to its setpoint's `send` returning is recorded in a
//! [`LatencyHistogram`] and reported in the [`RunSummary`]. With `companion.poll_window_us`
//! set, the loop polls for the next expected gyro datagram instead of sleeping until it
//! ([`ArrivalPredictor`], [`MAX_POLL_PERIOD`]).
//!
//! Input: an [`Address`]; output: a [`RunSummary`] (messages in/out, bad frames, counters,
//! events). Clocks are read here (tokio's monotonic `Instant`) and passed in as `now_s`.

use super::companion::{Companion, Counters, Detection, Event, OutputMode};
use super::dialect::MavMessage;
use super::frame::{encode, FrameParser, FrameStats};
use super::latency::{LatencyHistogram, LatencySummary};
use super::mapping;
use super::transport::{Address, Link};
use crate::config::Config;
use mavftc_sitl::Airframe;
use mavlink_core::MavHeader;
use std::collections::VecDeque;
use std::future::Future;
use std::sync::atomic::{AtomicU64, AtomicU8, Ordering};
use std::sync::Arc;

/// Live values for a status line, shared with the caller.
#[derive(Debug, Default)]
pub struct Live {
    /// SITL simulation time (µs).
    pub sim_us: AtomicU64,
    /// SITL mode (0 AUTO, 1 OFFBOARD).
    pub sitl_mode: AtomicU8,
    /// Companion supervisor state.
    pub state: AtomicU8,
    /// Companion fault estimate norm (mrad/s²).
    pub fault_mrad_s2: AtomicU64,
}
use tokio::time::{Duration, Instant};

/// What a run did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunSummary {
    pub messages_in: u64,
    pub messages_out: u64,
    pub frames: FrameStats,
    pub counters: Counters,
    pub send_errors: u64,
    pub unsent_no_peer_bytes: u64,
    pub autopilot: Option<String>,
    pub final_state: String,
    /// Datagram received → its setpoint sent, measured in this process (µs).
    pub setpoint_latency: LatencySummary,
    /// Datagram received → its setpoint encoded and about to be sent (µs): the part of
    /// `setpoint_latency` that is ours rather than the operating system's `send`.
    pub setpoint_ready_latency: LatencySummary,
    /// Reports dropped because the low-priority output queue was full (counted, never silent).
    pub reports_dropped: u64,
    /// Fault declarations with the sample time at which each was made.
    pub detections: Vec<Detection>,
    #[serde(skip)]
    pub events: Vec<Event>,
}

impl RunSummary {
    pub fn print(&self) {
        eprintln!("mavftc run summary:");
        eprintln!(
            "  autopilot: {}",
            self.autopilot.as_deref().unwrap_or("none found")
        );
        eprintln!(
            "  messages in {} / out {}; send errors {}",
            self.messages_in, self.messages_out, self.send_errors
        );
        let f = &self.frames;
        eprintln!("  bad input: CRC {} | unknown id {} | malformed {} | skipped bytes {} | rejected values {} | wrong source {}", f.crc_errors, f.unknown_ids, f.malformed, f.bytes_skipped, self.counters.rejected_values, self.counters.wrong_target);
        let c = &self.counters;
        eprintln!("  gyro samples {} (duplicates {}, out of order {}, gap resets {}, superseded source {})", c.gyro_samples, c.duplicates, c.out_of_order, c.gap_resets, c.superseded_source);
        eprintln!("  setpoints sent {}; reports {}; STATUSTEXT {}; telemetry losses {}; faults declared {}", c.setpoints_sent, c.status_sent, c.statustext_sent, c.telemetry_losses, c.faults_declared);
        eprintln!(
            "  stream requests accepted {} refused {}",
            c.interval_acks_accepted, c.interval_acks_refused
        );
        let l = &self.setpoint_latency;
        if l.count > 0 {
            eprintln!(
                "  setpoint latency (datagram in → setpoint out, in process): p50 {:.0} µs, p99 {:.0} µs, max {:.0} µs over {}",
                l.p50_us, l.p99_us, l.max_us, l.count
            );
            let r = &self.setpoint_ready_latency;
            eprintln!(
                "    of which before the send call: p50 {:.0} µs, p99 {:.0} µs",
                r.p50_us, r.p99_us
            );
        }
        if self.reports_dropped > 0 {
            eprintln!(
                "  reports dropped (output queue full): {}",
                self.reports_dropped
            );
        }
        for d in &self.detections {
            eprintln!(
                "  fault declared at sample t = {:.3} s: {}",
                d.sample_t_s, d.blamed
            );
        }
        eprintln!("  final supervisor state: {}", self.final_state);
        for e in &self.events {
            eprintln!("  [{:8.3} s] {}", e.t_s, e.text);
        }
    }
}

/// Frames out with our header and a running sequence number.
pub struct Sender {
    seq: u8,
    buf: Vec<u8>,
    /// One encoded frame while packing (reused; no allocation per flush).
    frame: Vec<u8>,
    pub sent: u64,
    pub errors: u64,
}

impl Default for Sender {
    fn default() -> Self {
        Self {
            seq: 0,
            buf: Vec::with_capacity(2048),
            frame: Vec::with_capacity(300),
            sent: 0,
            errors: 0,
        }
    }
}

impl Sender {
    /// Encode and send one message.
    pub async fn send_one(&mut self, link: &mut Link, ids: (u8, u8), m: &MavMessage) {
        self.buf.clear();
        encode(
            MavHeader {
                system_id: ids.0 as u32,
                component_id: ids.1,
                sequence: self.seq,
            },
            m,
            &mut self.buf,
        );
        self.seq = self.seq.wrapping_add(1);
        match link.send(&self.buf).await {
            Ok(()) => self.sent += 1,
            Err(e) => {
                self.errors += 1;
                tracing::debug!("send failed: {e}");
            }
        }
    }

    pub async fn flush(&mut self, link: &mut Link, ids: (u8, u8), msgs: &mut Vec<MavMessage>) {
        for m in msgs.drain(..) {
            self.send_one(link, ids, &m).await;
        }
    }

    /// Send `msgs` packed several frames to a datagram (at most [`PACK_BYTES`] each), as PX4
    /// and mavlink-router do on UDP: one system call per step instead of one per message.
    pub async fn flush_packed(
        &mut self,
        link: &mut Link,
        ids: (u8, u8),
        msgs: &mut Vec<MavMessage>,
    ) {
        self.buf.clear();
        let mut frames = 0u64;
        let mut frame = std::mem::take(&mut self.frame);
        for m in msgs.drain(..) {
            frame.clear();
            encode(
                MavHeader {
                    system_id: ids.0 as u32,
                    component_id: ids.1,
                    sequence: self.seq,
                },
                &m,
                &mut frame,
            );
            self.seq = self.seq.wrapping_add(1);
            if !self.buf.is_empty() && self.buf.len() + frame.len() > PACK_BYTES {
                self.send_buf(link, frames).await;
                frames = 0;
            }
            self.buf.extend_from_slice(&frame);
            frames += 1;
        }
        if frames > 0 {
            self.send_buf(link, frames).await;
        }
        self.frame = frame;
    }

    async fn send_buf(&mut self, link: &mut Link, frames: u64) {
        match link.send(&self.buf).await {
            Ok(()) => self.sent += frames,
            Err(e) => {
                self.errors += frames;
                tracing::debug!("send failed: {e}");
            }
        }
        self.buf.clear();
    }
}

/// Largest datagram [`Sender::flush_packed`] builds (bytes): under a 1500-byte Ethernet MTU
/// with IP and UDP headers.
pub const PACK_BYTES: usize = 1400;

/// Run the companion until `shutdown` completes.
pub async fn run_companion(
    addr: &Address,
    airframe: Airframe,
    cfg: &Config,
    mode: OutputMode,
    live: Option<Arc<Live>>,
    shutdown: impl Future<Output = ()>,
) -> anyhow::Result<RunSummary> {
    let mut link = Link::open(addr)
        .await
        .map_err(|e| anyhow::anyhow!("opening {addr:?}: {e}"))?;
    let mut comp = Companion::new(airframe, cfg, mode)?;
    let mut parser = FrameParser::new();
    let mut out = Vec::with_capacity(64);
    let mut sender = Sender::default();
    let mut buf = vec![0u8; 65536];
    let mut messages_in = 0u64;
    let t0 = Instant::now();
    let mut tick = tokio::time::interval(Duration::from_millis(10));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut low: VecDeque<MavMessage> = VecDeque::with_capacity(LOW_QUEUE_CAP);
    let mut reports_dropped = 0u64;
    let mut latency = LatencyHistogram::new();
    let mut ready = LatencyHistogram::new();
    let poll_window = std::time::Duration::from_secs_f64(cfg.companion.poll_window_us * 1e-6);
    #[cfg(unix)]
    let poll_fd = link.udp_fd().filter(|_| !poll_window.is_zero());
    #[cfg(not(unix))]
    let poll_fd: Option<i32> = None;
    let mut arrivals = ArrivalPredictor::default();
    tokio::pin!(shutdown);
    loop {
        let window = poll_fd
            .and(arrivals.window(poll_window))
            .filter(|&(_, give_up)| std::time::Instant::now() < give_up);
        tokio::select! {
            biased;
            _ = &mut shutdown => break,
            r = link.recv(&mut buf) => {
                let n = match r {
                    Ok(n) => n,
                    Err(e) => {
                        tracing::warn!("receive error: {e}");
                        tokio::time::sleep(Duration::from_millis(10)).await;
                        continue;
                    }
                };
                let rx = std::time::Instant::now();
                let now = t0.elapsed().as_secs_f64();
                parser.push(&buf[..n]);
                while let Some((h, msg, _)) = parser.next_frame() {
                    messages_in += 1;
                    let sys = h.system_id as u8;
                    match mapping::decode(&msg) {
                        Ok(inb) => {
                            // ATTITUDE carries rates too: feed them as a (lower-grade) gyro sample.
                            comp.on_message(now, sys, h.component_id, &inb, &mut out);
                            if let Some(r) = mapping::attitude_rates(&msg) {
                                match r {
                                    Ok((t, rates)) => comp.on_message(now, sys, h.component_id, &mapping::Inbound::Gyro { time_us: t, rates_rad_s: rates, source: mapping::GyroSource::Attitude }, &mut out),
                                    Err(e) => { tracing::debug!("rejected: {e}"); comp.on_rejected(); }
                                }
                            }
                        }
                        Err(e) => {
                            tracing::debug!("rejected: {e}");
                            comp.on_rejected();
                        }
                    }
                }
                let ids = comp.header_ids();
                let mut setpoint = false;
                for m in out.drain(..) {
                    if matches!(m, MavMessage::SET_ATTITUDE_TARGET(_) | MavMessage::COMMAND_LONG(_)) {
                        if !setpoint && matches!(m, MavMessage::SET_ATTITUDE_TARGET(_)) {
                            ready.record_s(rx.elapsed().as_secs_f64());
                        }
                        sender.send_one(&mut link, ids, &m).await;
                        setpoint |= matches!(m, MavMessage::SET_ATTITUDE_TARGET(_));
                    } else {
                        queue_low(&mut low, m, &mut reports_dropped);
                    }
                }
                if setpoint {
                    latency.record_s(rx.elapsed().as_secs_f64());
                    arrivals.on_arrival(rx);
                }
            }
            _ = tick.tick() => {
                comp.on_tick(t0.elapsed().as_secs_f64(), &mut out);
                if let Some(l) = &live {
                    l.state.store(comp.supervisor_state() as u8, Ordering::Relaxed);
                    l.fault_mrad_s2.store((comp.fault_estimate().norm() * 1e3) as u64, Ordering::Relaxed);
                }
                for m in out.drain(..) {
                    queue_low(&mut low, m, &mut reports_dropped);
                }
            }
            _ = std::future::ready(()), if !low.is_empty() => {
                if let Some(m) = low.pop_front() {
                    let ids = comp.header_ids();
                    sender.send_one(&mut link, ids, &m).await;
                }
            }
            // Nothing queued and the next gyro datagram due soon: poll for it (see
            // `companion.poll_window_us`); a datagram wins the next turn's biased select.
            _ = poll_for_datagram(poll_fd, window), if window.is_some() && low.is_empty() => {}
        }
    }
    // Whatever is still queued goes out before the summary (a clean end loses nothing).
    let ids = comp.header_ids();
    for m in low.drain(..) {
        sender.send_one(&mut link, ids, &m).await;
    }
    let (detections, events) = comp.take_log();
    Ok(RunSummary {
        messages_in,
        messages_out: sender.sent,
        frames: parser.stats,
        counters: comp.counters(),
        send_errors: sender.errors,
        unsent_no_peer_bytes: link.unsent_no_peer,
        autopilot: comp
            .autopilot()
            .map(|(s, c, k)| format!("{k:?} sys {s} comp {c}")),
        final_state: format!("{:?}", comp.supervisor_state()),
        setpoint_latency: latency.summary(),
        setpoint_ready_latency: ready.summary(),
        reports_dropped,
        detections,
        events,
    })
}

/// Sleep in `ppoll` until the window opens (or a datagram comes), then keep the thread awake
/// until the window closes, yielding so that the runtime polls the socket at every turn
/// (tokio's `yield_now` defers the task's wake until the I/O driver has been polled with a
/// zero timeout, so a datagram that came is seen at the next turn and wins the biased select,
/// which drops this future).
/// The blocking part is bounded by [`MAX_POLL_PERIOD`]; the companion's runtime has this one
/// task, so nothing else waits on it.
#[cfg(unix)]
async fn poll_for_datagram(
    fd: Option<std::os::fd::RawFd>,
    window: Option<(std::time::Instant, std::time::Instant)>,
) {
    let (Some(fd), Some((open, close))) = (fd, window) else {
        return;
    };
    let now = std::time::Instant::now();
    if now < open {
        if let Err(e) = super::transport::wait_readable(fd, (open - now).min(MAX_POLL_PERIOD)) {
            tracing::debug!("ppoll: {e}");
            return;
        }
    }
    // Yield at least once even when `ppoll` saw the datagram: the runtime learns of it only
    // when its driver runs, and the receive branch then takes it.
    loop {
        tokio::task::yield_now().await;
        if std::time::Instant::now() >= close {
            break;
        }
    }
}

#[cfg(not(unix))]
async fn poll_for_datagram(
    _fd: Option<i32>,
    _window: Option<(std::time::Instant, std::time::Instant)>,
) {
}

/// Gyro streams slower than this period are never polled for (the wait before the window
/// would hold the runtime too long).
pub const MAX_POLL_PERIOD: std::time::Duration = std::time::Duration::from_millis(20);

/// When the next gyro datagram is due, from the arrival times of those before it (wall
/// clock, the companion's own `Instant`s): an average of the inter-arrival time that ignores
/// single outliers (a late or bunched datagram) and adopts a new rate after
/// [`ArrivalPredictor::ADOPT_AFTER`] intervals in a row disagree with the old one.
#[derive(Debug, Clone, Default)]
pub struct ArrivalPredictor {
    last: Option<std::time::Instant>,
    period_s: Option<f64>,
    disagreeing: u32,
}

impl ArrivalPredictor {
    /// Consecutive intervals outside [period / 2, 2 × period] after which the rate is re-learnt.
    pub const ADOPT_AFTER: u32 = 8;
    /// Weight of a new interval in the running average.
    const GAIN: f64 = 0.05;

    /// A gyro datagram (one that produced a setpoint) arrived at `t`.
    pub fn on_arrival(&mut self, t: std::time::Instant) {
        if let Some(last) = self.last {
            let dt = t.saturating_duration_since(last).as_secs_f64();
            match self.period_s {
                Some(p) if dt > 0.5 * p && dt < 2.0 * p => {
                    self.period_s = Some(p + Self::GAIN * (dt - p));
                    self.disagreeing = 0;
                }
                Some(_) => {
                    self.disagreeing += 1;
                    if self.disagreeing >= Self::ADOPT_AFTER {
                        self.period_s = Some(dt);
                        self.disagreeing = 0;
                    }
                }
                None if dt > 0.0 => self.period_s = Some(dt),
                None => {}
            }
        }
        self.last = Some(t);
    }

    /// The expected inter-arrival time (s), once learnt.
    pub fn period_s(&self) -> Option<f64> {
        self.period_s
    }

    /// (open, close): `half_width` either side of the next expected arrival; None before the
    /// rate is learnt, for a zero width, or for streams slower than [`MAX_POLL_PERIOD`].
    pub fn window(
        &self,
        half_width: std::time::Duration,
    ) -> Option<(std::time::Instant, std::time::Instant)> {
        let (last, p) = (self.last?, self.period_s?);
        if half_width.is_zero() || p > MAX_POLL_PERIOD.as_secs_f64() {
            return None;
        }
        let due = last + std::time::Duration::from_secs_f64(p);
        Some((due.checked_sub(half_width).unwrap_or(due), due + half_width))
    }
}

/// Capacity of the companion's low-priority output queue (messages). At the default report
/// rate one tick produces about a dozen messages, so this is seconds of backlog on a slow link.
pub const LOW_QUEUE_CAP: usize = 1024;

/// Queue a low-priority message; when full, the oldest is dropped and counted.
fn queue_low(q: &mut VecDeque<MavMessage>, m: MavMessage, dropped: &mut u64) {
    if q.len() >= LOW_QUEUE_CAP {
        q.pop_front();
        *dropped += 1;
    }
    q.push_back(m);
}

use super::sitl_face::{SitlAutopilot, SitlOptions, PHYSICS_DT_S};

/// How the SITL's simulation time relates to wall time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pace {
    /// Simulation time = wall time × speedup.
    RealTime { speedup: f64 },
    /// In step with a companion in `rates`/`attitude` mode: t is held at 0 (telemetry repeated
    /// every 50 ms) until the first SET_ATTITUDE_TARGET; from then on, after each IMU sample the
    /// SITL waits (at most `LOCKSTEP_TIMEOUT`, counted) for the next setpoint, so a run is
    /// deterministic for a seed and scenario and goes as fast as the round trip allows.
    Lockstep,
}

/// Longest wall-clock wait for a companion setpoint in lockstep.
pub const LOCKSTEP_TIMEOUT: Duration = Duration::from_millis(200);

/// What a SITL run did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SitlSummary {
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    pub messages_in: u64,
    pub messages_out: u64,
    pub frames: FrameStats,
    pub rejected_values: u64,
    pub setpoints_received: u64,
    pub lockstep_timeouts: u64,
    /// Body-rate tracking RMSE against the scripted reference after t = 2 s (rad/s).
    pub track_rmse_rad_s: [f64; 3],
}

/// Run the SITL autopilot on `addr` until `duration_s` of simulation time (or shutdown).
pub async fn run_sitl(
    addr: &Address,
    af: Airframe,
    opts: SitlOptions,
    pace: Pace,
    duration_s: Option<f64>,
    live: Option<Arc<Live>>,
    shutdown: impl Future<Output = ()>,
) -> anyhow::Result<(SitlSummary, SitlAutopilot)> {
    let mut link = Link::open(addr)
        .await
        .map_err(|e| anyhow::anyhow!("opening {addr:?}: {e}"))?;
    let mut ap = SitlAutopilot::new(af, opts);
    let mut parser = FrameParser::new();
    let mut out: Vec<MavMessage> = Vec::with_capacity(64);
    let mut sender = Sender::default();
    let mut buf = vec![0u8; 65536];
    let mut messages_in = 0u64;
    let mut rejected = 0u64;
    let mut timeouts = 0u64;
    let t0 = Instant::now();
    let ids = (1u8, 1u8);
    tokio::pin!(shutdown);
    let end = duration_s.unwrap_or(f64::INFINITY);
    let mut last_snapshot: Option<Instant> = None;
    'outer: loop {
        // Half a step of tolerance: simulation time is a sum of 1 ms steps.
        if ap.t_s() + 0.5 * PHYSICS_DT_S >= end {
            break;
        }
        // Decide how far to run the physics before looking at the link again.
        let (target_t, wait) = match pace {
            Pace::RealTime { speedup } => (
                t0.elapsed().as_secs_f64() * speedup,
                Some(Duration::from_millis(1)),
            ),
            Pace::Lockstep if !ap.has_setpoint() => {
                // Hold t until a companion answers: repeat the telemetry every 50 ms.
                if last_snapshot
                    .map(|t: Instant| t.elapsed() >= Duration::from_millis(50))
                    .unwrap_or(true)
                {
                    ap.snapshot(&mut out);
                    last_snapshot = Some(Instant::now());
                }
                (ap.t_s(), Some(Duration::from_millis(50)))
            }
            Pace::Lockstep => {
                if ap.lockstep_waiting {
                    (ap.t_s(), Some(LOCKSTEP_TIMEOUT))
                } else {
                    (ap.t_s() + 0.02, None)
                }
            }
        };
        while ap.t_s() + 0.5 * PHYSICS_DT_S < target_t.min(end) && !ap.lockstep_waiting {
            ap.step(&mut out);
            let imu = ap.streams_due(&mut out);
            if imu && pace == Pace::Lockstep {
                ap.begin_lockstep_wait();
            }
        }
        sender.flush_packed(&mut link, ids, &mut out).await;
        if let Some(l) = &live {
            l.sim_us.store((ap.t_s() * 1e6) as u64, Ordering::Relaxed);
            l.sitl_mode.store(ap.mode() as u8, Ordering::Relaxed);
        }
        // Read what is there (non-blocking in lockstep free-run; bounded wait otherwise). An
        // IMU sample sent by the steps just taken starts a lockstep wait here.
        let wait = if pace == Pace::Lockstep && ap.lockstep_waiting {
            Some(LOCKSTEP_TIMEOUT)
        } else {
            wait
        };
        let deadline = wait.map(|w| Instant::now() + w);
        loop {
            let spin = pace == Pace::Lockstep && ap.lockstep_waiting && link.can_try_recv();
            let recv = async {
                match deadline {
                    // Lockstep: poll for the companion's answer instead of sleeping on it (a
                    // sleeping thread costs a wake-up per sample; lockstep is a batch mode
                    // that may use a core). Yielding lets `shutdown` be polled.
                    Some(d) if spin => loop {
                        match link.try_recv(&mut buf) {
                            Ok(Some(n)) => break Some(Ok(n)),
                            Err(e) => break Some(Err(e)),
                            Ok(None) => {}
                        }
                        if Instant::now() >= d {
                            break None;
                        }
                        tokio::task::yield_now().await;
                    },
                    Some(d) => tokio::time::timeout_at(d, link.recv(&mut buf)).await.ok(),
                    None => tokio::time::timeout(Duration::from_micros(0), link.recv(&mut buf))
                        .await
                        .ok(),
                }
            };
            let r = tokio::select! {
                r = recv => r,
                _ = &mut shutdown => break 'outer,
            };
            let Some(r) = r else {
                if ap.lockstep_waiting {
                    timeouts += 1;
                    ap.lockstep_waiting = false;
                }
                break;
            };
            let Ok(n) = r else { break };
            // Route what one client says to the others (GCS ↔ companion), as autopilots do.
            let _ = link.forward_to_others(&buf[..n]).await;
            parser.push(&buf[..n]);
            while let Some((h, msg, _)) = parser.next_frame() {
                messages_in += 1;
                ap.sender = (h.system_id as u8, h.component_id);
                match mapping::decode(&msg) {
                    Ok(m) => ap.on_message(&m, &mut out),
                    Err(e) => {
                        tracing::debug!("SITL rejected: {e}");
                        rejected += 1;
                    }
                }
            }
            sender.flush_packed(&mut link, ids, &mut out).await;
            if pace == Pace::Lockstep && !ap.lockstep_waiting {
                break;
            }
            if matches!(pace, Pace::RealTime { .. }) {
                break;
            }
        }
    }
    let rm = ap.track.rmse();
    Ok((
        SitlSummary {
            sim_time_s: ap.t_s(),
            wall_time_s: t0.elapsed().as_secs_f64(),
            messages_in,
            messages_out: sender.sent,
            frames: parser.stats,
            rejected_values: rejected,
            setpoints_received: ap.setpoints_received,
            lockstep_timeouts: timeouts,
            track_rmse_rad_s: [rm[0], rm[1], rm[2]],
        },
        ap,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    #[test]
    fn arrival_predictor_learns_the_rate_ignores_outliers_and_adopts_a_new_rate() {
        let t0 = Instant::now();
        let at = |us: u64| t0 + Duration::from_micros(us);
        let mut p = ArrivalPredictor::default();
        let w = Duration::from_micros(100);
        assert!(p.window(w).is_none(), "nothing learnt yet");
        p.on_arrival(at(0));
        assert!(p.window(w).is_none(), "one arrival gives no rate");
        for k in 1..=50 {
            p.on_arrival(at(k * 1000));
        }
        assert!((p.period_s().unwrap() - 1e-3).abs() < 1e-9);
        let (open, close) = p.window(w).unwrap();
        assert_eq!(open, at(50_900));
        assert_eq!(close, at(51_100));
        assert!(p.window(Duration::ZERO).is_none(), "zero width: never poll");
        // One late datagram (3 ms gap) is not a new rate.
        p.on_arrival(at(54_000));
        assert!((p.period_s().unwrap() - 1e-3).abs() < 1e-9);
        // The stream slows to 4 ms: adopted after ADOPT_AFTER intervals in a row.
        let mut t = 54_000;
        for _ in 0..ArrivalPredictor::ADOPT_AFTER {
            t += 4000;
            p.on_arrival(at(t));
        }
        assert!((p.period_s().unwrap() - 4e-3).abs() < 1e-9);
        // Slower than MAX_POLL_PERIOD: no window.
        for _ in 0..ArrivalPredictor::ADOPT_AFTER {
            t += 50_000;
            p.on_arrival(at(t));
        }
        assert!(p.window(w).is_none());
    }
}
