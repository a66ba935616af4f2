//! The async edge loops: read bytes → frames → domain messages → a sans-IO core → frames
//! out. One task each, `tokio::select!` over the link, a tick and the shutdown signal.
//!
//! - [`run_companion`] (`companion_loop.rs`): the companion on an [`Address`], until shutdown;
//!   output a [`RunSummary`]. A lost connection is healed by the transport and reported by
//!   the companion ([`crate::companion::Companion::on_link_event`]); no loop ever spins on a
//!   closed socket (receive errors pause [`RECV_ERROR_PAUSE`]). The setpoint path has priority: what a datagram produces for the
//!   vehicle (`SET_ATTITUDE_TARGET`, `COMMAND_LONG`, in the order produced) is sent straight
//!   after that datagram is processed; every other output (reports, STATUSTEXT) waits in a
//!   bounded queue ([`LOW_QUEUE_CAP`]) and goes out one message per loop turn when no input is
//!   pending (`biased` select: input first). The time from a datagram's `recv` returning to
//!   its setpoint's `send` returning is recorded in a
//! [`LatencyHistogram`](crate::latency::LatencyHistogram). With
//!   `companion.poll_window_us` set, the loop polls for the next expected gyro datagram
//!   instead of sleeping until it ([`ArrivalPredictor`], [`MAX_POLL_PERIOD`]).
//! - [`run_sitl`] (`sitl_loop.rs`): the built-in SITL autopilot on an [`Address`], in real
//!   time or in lockstep with a companion ([`Pace`]); output a [`SitlSummary`].
//! - [`Sender`] (`sender.rs`): frames out with our header and a running sequence number,
//!   signed when a key is given.
//! - `signing.rs`: MAVLink 2 signing at the edge ([`SigningOptions`], [`EdgeSigning`]):
//!   incoming frames verified before mapping, the wall clock read once per event
//!   ([`wall_timestamp`]), counters in [`SigningSummary`].
//!
//! Clocks are read here only (tokio's monotonic `Instant`) and passed to the sans-IO cores as
//! `now_s` (s since the loop started); with signing, the wall clock too, once per event, as
//! the signing timestamp.

mod companion_loop;
mod sender;
mod signing;
mod sitl_loop;

pub use companion_loop::{
    deliver, run_companion, run_companion_with, ArrivalPredictor, RunOptions, LOW_QUEUE_CAP,
    MAX_POLL_PERIOD, RECV_ERROR_PAUSE, TICK_PERIOD,
};
pub use sender::{Sender, PACK_BYTES};
pub use signing::{wall_timestamp, EdgeSigning, SigningOptions, SigningSummary};
pub use sitl_loop::{run_sitl, run_sitl_signed, Pace, SitlSummary, LOCKSTEP_TIMEOUT};

use super::companion::{Counters, Detection, Event};
use super::frame::FrameStats;
use super::latency::LatencySummary;
use super::transport::LinkStats;
use std::sync::atomic::{AtomicU64, AtomicU8};

/// Why a loop could not start (once running, a loop ends only on shutdown or, for the SITL,
/// at the end of its simulated time; link errors on the way are counted, not fatal).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("opening {addr:?}: {source}")]
    Open {
        addr: super::transport::Address,
        source: std::io::Error,
    },
    #[error(transparent)]
    Companion(#[from] super::companion::CompanionError),
    #[error("MAVLink signing key")]
    SigningKey(#[from] super::signing::KeyError),
    #[error(transparent)]
    Tlog(#[from] super::tlog::TlogError),
}

/// Open the loop's link, or say which address could not be opened.
async fn open_link(addr: &super::transport::Address) -> Result<super::transport::Link, RunError> {
    super::transport::Link::open(addr)
        .await
        .map_err(|source| RunError::Open {
            addr: addr.clone(),
            source,
        })
}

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

/// What a run did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunSummary {
    pub messages_in: u64,
    pub messages_out: u64,
    pub frames: FrameStats,
    pub counters: Counters,
    pub send_errors: u64,
    pub unsent_no_peer_bytes: u64,
    /// The connection: losses, recoveries, failed attempts, bytes dropped while down.
    pub link: LinkStats,
    /// Receive errors (UDP socket, `accept`), each followed by a pause.
    pub recv_errors: u64,
    pub autopilot: Option<String>,
    pub final_state: String,
    /// The flight-phase gate at the end ("open" or "closed: <reason>").
    pub detector_gate: String,
    /// The monitor-mode rate reference in use at the end (ATTITUDE_TARGET, PID_TUNING, ...).
    pub reference_source: String,
    /// Datagram received → each setpoint computed from it sent, measured in this process (µs);
    /// one entry per setpoint (a datagram packing several gyro samples gives several).
    pub setpoint_latency: LatencySummary,
    /// Datagram received → its setpoint encoded and about to be sent (µs): the part of
    /// `setpoint_latency` that is ours rather than the operating system's `send`.
    pub setpoint_ready_latency: LatencySummary,
    /// Reports dropped because the low-priority output queue was full (counted, never silent).
    pub reports_dropped: u64,
    /// MAVLink 2 signing: frames signed, incoming verdicts and refusals (None: no key).
    pub signing: Option<SigningSummary>,
    /// The tlog written (`--tlog`): records, bytes, write errors (None: none asked for).
    pub tlog: Option<crate::tlog::TlogWriteStats>,
    /// Supervisor transitions (autopilot sample time, from, to), from the event log.
    pub transitions: Vec<crate::replay::TransitionRecord>,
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
        eprintln!("  bad input: CRC {} | unknown id {} | malformed {} | bad flags {} | cut by datagram end {} | skipped bytes {} of {} | rejected values {} | wrong source {}", f.crc_errors, f.unknown_ids, f.malformed, f.bad_flags, f.truncated, f.bytes_skipped, f.bytes_in, self.counters.rejected_values, self.counters.wrong_target);
        let k = &self.link;
        eprintln!("  link: lost {} | restored {} | failed attempts {} | bytes dropped while down {} | receive errors {}", k.disconnects, k.reconnects, k.connect_failures, k.unsent_link_down_bytes, self.recv_errors);
        let c = &self.counters;
        eprintln!("  gyro samples {} (duplicates {}, out of order {}, gap resets {}, superseded source {})", c.gyro_samples, c.duplicates, c.out_of_order, c.gap_resets, c.superseded_source);
        eprintln!("  source: before heartbeat {} | wrong system {} | wrong component {} | foreign heartbeats {} | candidates released {}; stale servo {} | stale attitude {} | judged without accelerometer {}", c.before_heartbeat, c.wrong_system, c.wrong_component, c.foreign_heartbeats, c.candidates_released, c.stale_servo, c.stale_attitude, c.no_specific_force);
        eprintln!("  setpoints sent {}; reports {}; STATUSTEXT {}; telemetry losses {}; faults declared {}", c.setpoints_sent, c.status_sent, c.statustext_sent, c.telemetry_losses, c.faults_declared);
        eprintln!(
            "  stream requests accepted {} refused {}; streams granted {} given up {}; fast interval {} µs, slow {} µs; STATUSTEXT held back as repeats {}",
            c.interval_acks_accepted, c.interval_acks_refused, c.streams_granted, c.streams_given_up,
            c.stream_fast_interval_us, c.stream_slow_interval_us, c.statustext_suppressed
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
        if let Some(s) = &self.signing {
            eprintln!("  {}", s.line());
        }
        if let Some(t) = &self.tlog {
            eprintln!(
                "  tlog {}: {} records, {} bytes, write errors {}",
                t.path, t.records, t.bytes, t.write_errors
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
        eprintln!("  detector gate: {}", self.detector_gate);
        eprintln!("  rate reference: {}", self.reference_source);
        for e in &self.events {
            eprintln!("  [{:8.3} s] {}", e.t_s, e.text);
        }
    }
}
