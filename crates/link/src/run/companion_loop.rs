//! The companion's edge loop: datagrams in, the [`Companion`] in between, frames out, with
//! the setpoint path first (see the [module doc](super)).
//!
//! Input: an [`Address`], the airframe, the parameters and the output mode; output: a
//! [`RunSummary`] when `shutdown` completes (whatever is still queued is sent first).
//! The loop reads the monotonic clock and hands the companion `now_s` (s since start).
//! Frames are cut per datagram on UDP and from the stream on TCP/serial ([`Link::framing`]);
//! the link's connection events (lost, restored) go to [`Companion::on_link_event`] at every
//! turn, and the parser drops a lost stream's partial frame.
//!
//! Signing (`companion.signing_key_file`, see [`super::signing`]): every good frame is
//! checked before it is mapped (a refused one goes no further, counted); every frame out is
//! signed; the wall clock is read once per event (datagram, tick, queued send) for both.

use super::signing::{next_admitted, EdgeSigning, SigningOptions};
use super::{Live, RunSummary, Sender};
use crate::companion::{Companion, OutputMode};
use crate::config::Config;
use crate::dialect::MavMessage;
use crate::frame::FrameParser;
use crate::latency::LatencyHistogram;
use crate::mapping;
use crate::transport::{Address, Link};
use mavftc_sitl::Airframe;
use mavlink_core::MavHeader;
use std::collections::VecDeque;
use std::future::Future;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use tokio::time::{Duration, Instant};

/// The companion loop's state between turns.
struct Edge {
    link: Link,
    comp: Companion,
    parser: FrameParser,
    out: Vec<MavMessage>,
    sender: Sender,
    buf: Vec<u8>,
    messages_in: u64,
    t0: Instant,
    low: VecDeque<MavMessage>,
    /// When the low-priority queue was last served (see [`Edge::low_overdue`]).
    low_served: Instant,
    reports_dropped: u64,
    latency: LatencyHistogram,
    ready: LatencyHistogram,
    arrivals: ArrivalPredictor,
    recv_errors: u64,
    signing: Option<EdgeSigning>,
}

impl Edge {
    fn new(link: Link, comp: Companion, signing: Option<SigningOptions>) -> Self {
        let framing = link.framing();
        let (signing, signer) = EdgeSigning::split(signing);
        Self {
            link,
            comp,
            parser: FrameParser::with_framing(framing),
            out: Vec::with_capacity(64),
            sender: Sender::with_signer(signer),
            buf: vec![0u8; 65536],
            messages_in: 0,
            t0: Instant::now(),
            low: VecDeque::with_capacity(LOW_QUEUE_CAP),
            low_served: Instant::now(),
            reports_dropped: 0,
            latency: LatencyHistogram::new(),
            ready: LatencyHistogram::new(),
            arrivals: ArrivalPredictor::default(),
            recv_errors: 0,
            signing,
        }
    }

    /// The link's connection events to the companion (a lost stream's partial frame is
    /// dropped); what the companion says about them is low priority.
    fn on_link_events(&mut self) {
        while let Some(ev) = self.link.take_event() {
            self.parser.reset();
            let now = self.t0.elapsed().as_secs_f64();
            self.comp.on_link_event(now, &ev, &mut self.out);
        }
        for m in self.out.drain(..) {
            queue_low(&mut self.low, m, &mut self.reports_dropped);
        }
    }

    /// A receive error (UDP socket, `accept`): counted, logged at powers of two, and a pause
    /// of [`RECV_ERROR_PAUSE`] so that a persistent error cannot spin the loop.
    async fn on_recv_error(&mut self, err: std::io::Error) {
        self.recv_errors += 1;
        if self.recv_errors.is_power_of_two() {
            tracing::warn!("receive error ({} so far): {err}", self.recv_errors);
        } else {
            tracing::debug!("receive error: {err}");
        }
        tokio::time::sleep(RECV_ERROR_PAUSE).await;
    }

    /// `n` bytes came: feed their frames to the companion, send what is for the vehicle now
    /// and queue the rest.
    async fn on_datagram(&mut self, n: usize) {
        let rx = std::time::Instant::now();
        // A reconnection inside `recv`: its events first, so that the parser reset drops only
        // the old connection's bytes.
        self.on_link_events();
        let now = self.t0.elapsed().as_secs_f64();
        let wall = self.sender.stamp();
        let unix_us = self.sender.tlog_time_us();
        self.parser.push(&self.buf[..n]);
        while let Some((h, msg, _)) =
            next_admitted(&mut self.parser, &mut self.signing, &mut self.sender, wall)
        {
            self.sender.log_frame(unix_us, self.parser.last_frame());
            self.messages_in += 1;
            self.on_frame(now, &h, &msg);
        }
        let ids = self.comp.header_ids();
        let mut setpoint = false;
        for m in self.out.drain(..) {
            if matches!(
                m,
                MavMessage::SET_ATTITUDE_TARGET(_) | MavMessage::COMMAND_LONG(_)
            ) {
                let is_setpoint = matches!(m, MavMessage::SET_ATTITUDE_TARGET(_));
                if is_setpoint {
                    self.ready.record_s(rx.elapsed().as_secs_f64());
                }
                self.sender.send_one(&mut self.link, ids, &m).await;
                // Every setpoint is counted (a datagram packing several gyro samples yields
                // several), not one per datagram.
                if is_setpoint {
                    self.latency.record_s(rx.elapsed().as_secs_f64());
                }
                setpoint |= is_setpoint;
            } else {
                queue_low(&mut self.low, m, &mut self.reports_dropped);
            }
        }
        if setpoint {
            self.arrivals.on_arrival(rx);
        }
    }

    /// One frame to the companion ([`deliver`]).
    fn on_frame(&mut self, now: f64, h: &MavHeader, msg: &MavMessage) {
        deliver(&mut self.comp, now, h, msg, &mut self.out);
    }

    /// The companion's periodic work; its output is all low priority.
    fn on_tick(&mut self, live: Option<&Live>) {
        self.sender.stamp();
        self.comp
            .on_tick(self.t0.elapsed().as_secs_f64(), &mut self.out);
        if let Some(l) = live {
            l.state
                .store(self.comp.supervisor_state() as u8, Ordering::Relaxed);
            l.fault_mrad_s2.store(
                (self.comp.fault_estimate().norm() * 1e3) as u64,
                Ordering::Relaxed,
            );
        }
        for m in self.out.drain(..) {
            queue_low(&mut self.low, m, &mut self.reports_dropped);
        }
    }

    /// Low-priority messages have waited a whole tick: a link that always has a datagram
    /// ready (lockstep over a fast loopback) never leaves the select idle, so idle turns
    /// alone would starve the reports.
    fn low_overdue(&self) -> bool {
        !self.low.is_empty() && self.low_served.elapsed() >= TICK_PERIOD
    }

    /// Send the whole low-priority queue (bounded by its capacity): once per overdue tick,
    /// and at the end.
    async fn send_all_low(&mut self) {
        self.low_served = Instant::now();
        self.sender.stamp();
        let ids = self.comp.header_ids();
        while let Some(m) = self.low.pop_front() {
            self.sender.send_one(&mut self.link, ids, &m).await;
        }
    }

    async fn send_one_low(&mut self) {
        self.low_served = Instant::now();
        if let Some(m) = self.low.pop_front() {
            self.sender.stamp();
            let ids = self.comp.header_ids();
            self.sender.send_one(&mut self.link, ids, &m).await;
        }
    }

    /// Send whatever is still queued (a clean end loses nothing), then summarise.
    async fn finish(mut self) -> RunSummary {
        self.send_all_low().await;
        let (detections, events) = self.comp.take_log();
        RunSummary {
            messages_in: self.messages_in,
            messages_out: self.sender.sent,
            frames: self.parser.stats,
            counters: self.comp.counters(),
            send_errors: self.sender.errors,
            unsent_no_peer_bytes: self.link.unsent_no_peer,
            link: self.link.stats(),
            recv_errors: self.recv_errors,
            autopilot: self
                .comp
                .autopilot()
                .map(|(s, c, k)| format!("{k:?} sys {s} comp {c}")),
            final_state: format!("{:?}", self.comp.supervisor_state()),
            detector_gate: match self.comp.phase() {
                (true, _) => "open".into(),
                (false, Some(r)) => format!("closed: {r}"),
                (false, None) => "closed: no sample yet".into(),
            },
            reference_source: self.comp.reference_source().name().into(),
            setpoint_latency: self.latency.summary(),
            setpoint_ready_latency: self.ready.summary(),
            reports_dropped: self.reports_dropped,
            signing: self
                .signing
                .as_ref()
                .map(|s| s.summary(self.sender.signed, self.sender.sign_errors)),
            tlog: self.sender.finish_tlog(),
            transitions: crate::replay::transitions_from_events(&events),
            detections,
            events,
        }
    }
}

/// One decoded frame from `h`'s sender to the companion, as the live loop and the replay
/// ([`crate::replay`]) both do it: the mapped message, then ATTITUDE's rates as a (lower-grade)
/// gyro sample; a value the mapping refuses is counted ([`Companion::on_rejected`]).
pub fn deliver(
    comp: &mut Companion,
    now_s: f64,
    h: &MavHeader,
    msg: &MavMessage,
    out: &mut Vec<MavMessage>,
) {
    let (sys, cid) = (h.system_id as u8, h.component_id);
    match mapping::decode(msg) {
        Ok(inb) => {
            comp.on_message(now_s, sys, cid, &inb, out);
            match mapping::attitude_rates(msg) {
                Some(Ok((t, rates))) => {
                    let g = mapping::Inbound::Gyro {
                        time_us: t,
                        rates_rad_s: rates,
                        source: mapping::GyroSource::Attitude,
                        accel_m_s2: None,
                    };
                    comp.on_message(now_s, sys, cid, &g, out);
                }
                Some(Err(e)) => {
                    tracing::debug!("rejected: {e}");
                    comp.on_rejected();
                }
                None => {}
            }
        }
        Err(e) => {
            tracing::debug!("rejected: {e}");
            comp.on_rejected();
        }
    }
}

/// The period of [`Companion::on_tick`] in the live loop (10 ms); the replay ticks at the
/// same period on the log's clock.
pub const TICK_PERIOD: Duration = Duration::from_millis(10);

/// Options of a run beyond the parameters: outputs of the edge.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Record every frame received (that signing admitted) and sent to this tlog
    /// ([`crate::tlog`]), stamped with the wall clock's UNIX µs at the edge.
    pub tlog: Option<std::path::PathBuf>,
}

/// Run the companion until `shutdown` completes.
pub async fn run_companion(
    addr: &Address,
    airframe: Airframe,
    cfg: &Config,
    mode: OutputMode,
    live: Option<Arc<Live>>,
    shutdown: impl Future<Output = ()>,
) -> Result<RunSummary, super::RunError> {
    let opts = RunOptions::default();
    run_companion_with(addr, airframe, cfg, mode, live, &opts, shutdown).await
}

/// [`run_companion`] with the edge's [`RunOptions`] (a tlog).
pub async fn run_companion_with(
    addr: &Address,
    airframe: Airframe,
    cfg: &Config,
    mode: OutputMode,
    live: Option<Arc<Live>>,
    opts: &RunOptions,
    shutdown: impl Future<Output = ()>,
) -> Result<RunSummary, super::RunError> {
    // The key first: a bad key file is a start-up error, before any socket is opened.
    let signing = SigningOptions::from_params(&cfg.companion)?;
    let comp = Companion::new(airframe, cfg, mode)?;
    let link = super::open_link(addr).await?;
    let tlog = match &opts.tlog {
        Some(p) => Some(crate::tlog::TlogWriter::create(p)?),
        None => None,
    };
    let mut e = Edge::new(link, comp, signing);
    e.sender.set_tlog(tlog);
    let mut tick = tokio::time::interval(TICK_PERIOD);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let poll_window = std::time::Duration::from_secs_f64(cfg.companion.poll_window_us * 1e-6);
    #[cfg(unix)]
    let poll_fd = e.link.udp_fd().filter(|_| !poll_window.is_zero());
    #[cfg(not(unix))]
    let poll_fd: Option<i32> = None;
    tokio::pin!(shutdown);
    loop {
        e.on_link_events();
        let window = poll_fd
            .and(e.arrivals.window(poll_window))
            .filter(|&(_, give_up)| std::time::Instant::now() < give_up);
        tokio::select! {
            biased;
            _ = &mut shutdown => break,
            // Before the link, each at most once per TICK_PERIOD: the tick, and the reports
            // that waited a whole tick (a link that always has a datagram ready would
            // otherwise starve both).
            _ = tick.tick() => e.on_tick(live.as_deref()),
            _ = std::future::ready(()), if e.low_overdue() => e.send_all_low().await,
            r = e.link.recv(&mut e.buf) => match r {
                Ok(n) => e.on_datagram(n).await,
                Err(err) => e.on_recv_error(err).await,
            },
            _ = std::future::ready(()), if !e.low.is_empty() => e.send_one_low().await,
            // Nothing queued and the next gyro datagram due soon: poll for it (see
            // `companion.poll_window_us`); a datagram wins the next turn's biased select.
            _ = poll_for_datagram(poll_fd, window), if window.is_some() && e.low.is_empty() => {}
        }
    }
    Ok(e.finish().await)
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
        if let Err(e) = crate::transport::wait_readable(fd, (open - now).min(MAX_POLL_PERIOD)) {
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

/// Pause after a receive error before the next receive (s: 0.01), so that an error that
/// persists costs at most 100 wake-ups a second.
pub const RECV_ERROR_PAUSE: Duration = Duration::from_millis(10);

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
