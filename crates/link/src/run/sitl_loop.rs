//! The SITL autopilot's edge loop: the built-in [`SitlAutopilot`] on a [`Link`], its physics
//! advanced in 1 ms steps against wall time or in lockstep with a companion ([`Pace`]).
//!
//! Input: an [`Address`], the airframe, [`SitlOptions`], the pace and an optional duration of
//! simulation time (s); output: a [`SitlSummary`] and the autopilot (for its logs) when the
//! duration is reached or `shutdown` completes. What one client sends is forwarded to the
//! others (GCS ↔ companion), as autopilots do.
//!
//! Signing ([`run_sitl_signed`], `mavftc sitl --signing-key`): every frame the SITL sends is
//! signed, every good frame received is verified before the autopilot sees it (refused ones
//! are counted and go no further); forwarding between clients passes the bytes unchanged.

use super::signing::{next_admitted, EdgeSigning, SigningOptions, SigningSummary};
use super::{Live, Sender};
use crate::dialect::MavMessage;
use crate::frame::{FrameParser, FrameStats};
use crate::mapping;
use crate::sitl_face::{SitlAutopilot, SitlOptions, PHYSICS_DT_S};
use crate::transport::{Address, Link};
use mavftc_sitl::Airframe;
use std::future::Future;
use std::pin::Pin;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use tokio::time::{Duration, Instant};

/// Our (system, component) ids as the SITL autopilot.
const IDS: (u8, u8) = (1, 1);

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
    /// The connection: losses, recoveries, failed attempts, bytes dropped while down.
    pub link: crate::transport::LinkStats,
    /// Body-rate tracking RMSE against the scripted reference after t = 2 s (rad/s).
    pub track_rmse_rad_s: [f64; 3],
    /// MAVLink 2 signing: frames signed, incoming verdicts and refusals (None: no key).
    pub signing: Option<SigningSummary>,
}

/// The SITL loop's state between turns.
struct Edge {
    link: Link,
    ap: SitlAutopilot,
    parser: FrameParser,
    out: Vec<MavMessage>,
    sender: Sender,
    buf: Vec<u8>,
    messages_in: u64,
    rejected: u64,
    timeouts: u64,
    t0: Instant,
    last_snapshot: Option<Instant>,
    signing: Option<EdgeSigning>,
}

impl Edge {
    fn new(link: Link, ap: SitlAutopilot, signing: Option<SigningOptions>) -> Self {
        let framing = link.framing();
        let (signing, signer) = EdgeSigning::split(signing);
        Self {
            link,
            ap,
            parser: FrameParser::with_framing(framing),
            out: Vec::with_capacity(64),
            sender: Sender::with_signer(signer),
            buf: vec![0u8; 65536],
            messages_in: 0,
            rejected: 0,
            timeouts: 0,
            t0: Instant::now(),
            last_snapshot: None,
            signing,
        }
    }

    /// How far to run the physics before looking at the link again: (simulation time to
    /// reach, longest wait for input then).
    fn plan(&mut self, pace: Pace) -> (f64, Option<Duration>) {
        match pace {
            Pace::RealTime { speedup } => (
                self.t0.elapsed().as_secs_f64() * speedup,
                Some(Duration::from_millis(1)),
            ),
            Pace::Lockstep if !self.ap.has_setpoint() => {
                // Hold t until a companion answers: repeat the telemetry every 50 ms.
                if self
                    .last_snapshot
                    .map(|t: Instant| t.elapsed() >= Duration::from_millis(50))
                    .unwrap_or(true)
                {
                    self.ap.snapshot(&mut self.out);
                    self.last_snapshot = Some(Instant::now());
                }
                (self.ap.t_s(), Some(Duration::from_millis(50)))
            }
            Pace::Lockstep => {
                if self.ap.lockstep_waiting {
                    (self.ap.t_s(), Some(LOCKSTEP_TIMEOUT))
                } else {
                    (self.ap.t_s() + 0.02, None)
                }
            }
        }
    }

    /// Physics steps up to `until_s` (s), stopping at an IMU sample in lockstep.
    fn advance(&mut self, until_s: f64, pace: Pace) {
        while self.ap.t_s() + 0.5 * PHYSICS_DT_S < until_s && !self.ap.lockstep_waiting {
            self.ap.step(&mut self.out);
            let imu = self.ap.streams_due(&mut self.out);
            if imu && pace == Pace::Lockstep {
                self.ap.begin_lockstep_wait();
            }
        }
    }

    /// Read what is there until `wait` runs out (a lockstep wait ends at the setpoint; real
    /// time reads one datagram); false when `shutdown` completed.
    async fn read_replies<F: Future<Output = ()>>(
        &mut self,
        pace: Pace,
        wait: Option<Duration>,
        mut shutdown: Pin<&mut F>,
    ) -> bool {
        let deadline = wait.map(|w| Instant::now() + w);
        loop {
            let spin =
                pace == Pace::Lockstep && self.ap.lockstep_waiting && self.link.can_try_recv();
            let r = tokio::select! {
                r = recv_until(&mut self.link, &mut self.buf, deadline, spin) => r,
                _ = &mut shutdown => return false,
            };
            let Some(r) = r else {
                if self.ap.lockstep_waiting {
                    self.timeouts += 1;
                    self.ap.lockstep_waiting = false;
                }
                break;
            };
            let Ok(n) = r else { break };
            // Route what one client says to the others (GCS ↔ companion), as autopilots do.
            let _ = self.link.forward_to_others(&self.buf[..n]).await;
            self.take_in(n);
            self.sender
                .flush_packed(&mut self.link, IDS, &mut self.out)
                .await;
            if pace == Pace::Lockstep && !self.ap.lockstep_waiting {
                break;
            }
            if matches!(pace, Pace::RealTime { .. }) {
                break;
            }
        }
        true
    }

    /// The frames of `n` received bytes to the autopilot (after any connection event, which
    /// drops a lost stream's partial frame).
    fn take_in(&mut self, n: usize) {
        while self.link.take_event().is_some() {
            self.parser.reset();
        }
        let wall = self.sender.stamp();
        self.parser.push(&self.buf[..n]);
        while let Some((h, msg, _)) =
            next_admitted(&mut self.parser, &mut self.signing, &mut self.sender, wall)
        {
            self.messages_in += 1;
            self.ap.sender = (h.system_id as u8, h.component_id);
            match mapping::decode(&msg) {
                Ok(m) => self.ap.on_message(&m, &mut self.out),
                Err(e) => {
                    tracing::debug!("SITL rejected: {e}");
                    self.rejected += 1;
                }
            }
        }
    }

    fn finish(self) -> (SitlSummary, SitlAutopilot) {
        let rm = self.ap.track.rmse();
        (
            SitlSummary {
                sim_time_s: self.ap.t_s(),
                wall_time_s: self.t0.elapsed().as_secs_f64(),
                messages_in: self.messages_in,
                messages_out: self.sender.sent,
                frames: self.parser.stats,
                rejected_values: self.rejected,
                setpoints_received: self.ap.setpoints_received,
                lockstep_timeouts: self.timeouts,
                link: self.link.stats(),
                track_rmse_rad_s: [rm[0], rm[1], rm[2]],
                signing: self
                    .signing
                    .as_ref()
                    .map(|s| s.summary(self.sender.signed, self.sender.sign_errors)),
            },
            self.ap,
        )
    }
}

/// One datagram before `deadline` (None: only what is there now); None when none came.
/// With `spin`, poll for it instead of sleeping on it (a sleeping thread costs a wake-up per
/// sample; lockstep is a batch mode that may use a core); yielding lets `shutdown` be polled.
async fn recv_until(
    link: &mut Link,
    buf: &mut [u8],
    deadline: Option<Instant>,
    spin: bool,
) -> Option<std::io::Result<usize>> {
    match deadline {
        Some(d) if spin => loop {
            match link.try_recv(buf) {
                Ok(Some(n)) => break Some(Ok(n)),
                Err(e) => break Some(Err(e)),
                Ok(None) => {}
            }
            if Instant::now() >= d {
                break None;
            }
            tokio::task::yield_now().await;
        },
        Some(d) => tokio::time::timeout_at(d, link.recv(buf)).await.ok(),
        None => tokio::time::timeout(Duration::from_micros(0), link.recv(buf))
            .await
            .ok(),
    }
}

/// Run the SITL autopilot on `addr` until `duration_s` of simulation time (or shutdown),
/// without signing.
pub async fn run_sitl(
    addr: &Address,
    af: Airframe,
    opts: SitlOptions,
    pace: Pace,
    duration_s: Option<f64>,
    live: Option<Arc<Live>>,
    shutdown: impl Future<Output = ()>,
) -> Result<(SitlSummary, SitlAutopilot), super::RunError> {
    run_sitl_signed(addr, af, opts, pace, duration_s, None, live, shutdown).await
}

/// [`run_sitl`], signing and verifying with `signing` when given.
#[allow(clippy::too_many_arguments)]
pub async fn run_sitl_signed(
    addr: &Address,
    af: Airframe,
    opts: SitlOptions,
    pace: Pace,
    duration_s: Option<f64>,
    signing: Option<SigningOptions>,
    live: Option<Arc<Live>>,
    shutdown: impl Future<Output = ()>,
) -> Result<(SitlSummary, SitlAutopilot), super::RunError> {
    let link = super::open_link(addr).await?;
    let mut e = Edge::new(link, SitlAutopilot::new(af, opts), signing);
    tokio::pin!(shutdown);
    let end = duration_s.unwrap_or(f64::INFINITY);
    loop {
        // Half a step of tolerance: simulation time is a sum of 1 ms steps.
        if e.ap.t_s() + 0.5 * PHYSICS_DT_S >= end {
            break;
        }
        let (target_t, wait) = e.plan(pace);
        e.advance(target_t.min(end), pace);
        e.sender.stamp();
        e.sender.flush_packed(&mut e.link, IDS, &mut e.out).await;
        if let Some(l) = &live {
            l.sim_us.store((e.ap.t_s() * 1e6) as u64, Ordering::Relaxed);
            l.sitl_mode.store(e.ap.mode() as u8, Ordering::Relaxed);
        }
        // Read what is there (non-blocking in lockstep free-run; bounded wait otherwise). An
        // IMU sample sent by the steps just taken starts a lockstep wait here.
        let wait = if pace == Pace::Lockstep && e.ap.lockstep_waiting {
            Some(LOCKSTEP_TIMEOUT)
        } else {
            wait
        };
        if !e.read_replies(pace, wait, shutdown.as_mut()).await {
            break;
        }
    }
    Ok(e.finish())
}
