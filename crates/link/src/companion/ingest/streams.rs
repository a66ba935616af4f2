//! The stream requests: MAV_CMD_SET_MESSAGE_INTERVAL for the telemetry the companion uses,
//! backed off to what the autopilot grants.
//!
//! Inputs: the request target (system, component), the local time `now_s` (s), the rates
//! (`companion.stream_rate_hz`, `slow_stream_rate_hz`, `stream_min_rate_hz`, Hz), the
//! COMMAND_ACK results of our requests ([`Streams::on_ack`]) and the autopilot's STATUSTEXT
//! ([`Streams::on_text`]). Outputs: COMMAND_LONGs to send, the granted interval of each
//! stream (µs; [`Streams::granted_hz`], [`Streams::counts`]) and, once all requests are
//! settled, one [`Outcome`] to say (STATUSTEXT and event).
//!
//! Two groups: fast (HIGHRES_IMU, ATTITUDE, SERVO_OUTPUT_RAW, ATTITUDE_TARGET, VFR_HUD,
//! PID_TUNING, CURRENT_MODE) at `stream_rate_hz`, slow (EKF_STATUS_REPORT, EXTENDED_SYS_STATE,
//! NAV_CONTROLLER_OUTPUT, SCALED_PRESSURE, GLOBAL_POSITION_INT) at `slow_stream_rate_hz`.
//! Message ids are numbers on the wire: PID_TUNING (194) and EKF_STATUS_REPORT (193) are
//! ArduPilot's, asked for by id whether or not our dialect decodes them. CURRENT_MODE is in
//! the fast group for its latency, not its rate: PX4 sends it only when its vehicle status is
//! published (~2 Hz, and at once on a mode change) at any requested interval, so the fast
//! interval makes a mode change known within one such interval of it, where HEARTBEAT's
//! 1 Hz (PX4 refuses a faster one) leaves up to 1 s (measured: README, "PX4 v1.16 SITL").
//!
//! Contracts:
//! - the group's *leader* (its first stream not given up) searches the rate; the others wait
//!   for it and are asked at the leader's granted interval. A follower refused at that
//!   interval is given up at once (the rate is proven, so the message itself is refused, as a
//!   fixed-wing ArduPlane may do for ATTITUDE_TARGET or our SITL for VFR_HUD): not an error,
//!   one line in the outcome. This keeps the autopilot's own "too fast" STATUSTEXTs to the
//!   leader's few.
//! - the leader's search: on any refusal (DENIED, UNSUPPORTED, FAILED) the interval doubles
//!   (rate halved) until granted; a rate below `stream_min_rate_hz` gives the stream up.
//!   Once granted after a refusal, the interval is bisected in whole milliseconds between the
//!   longest refused and the shortest granted (ArduPilot counts intervals in ms and refuses
//!   those below floor(loop period µs / 800) ms), ending at the largest granted rate to 1 ms:
//!   250 Hz against ArduPlane at its 50 Hz loop gives 4, 8, 16 ms refused, 32, 28, 26, 25 ms
//!   granted, 24 ms refused: 40 Hz. The autopilot keeps the last interval it granted, which
//!   is always the shortest granted, so a refused probe changes nothing.
//! - one request is in flight at a time (an ACK does not name the message, so an autopilot
//!   that never answers one request, or a lost ACK, cannot shift the others' answers): the
//!   ACK settles it; it is sent again after 1 s without an ACK, at most [`MAX_TRIES`] times,
//!   then settled at the interval already granted, if any, else given up ("no ACK").
//!   ArduPilot's "Requested rate for message ID N too fast" STATUSTEXT marks N's request as
//!   refused, so that a lost ACK does not stall the search (its retry time counts as DENIED).
//! - a new target (system, component) starts every request again.

use crate::dialect::{self as d, MavMessage};
use crate::mapping::{self, ids};
use mavlink_core::MessageData;

mod text;
use text::outcome_of;
pub use text::{hz_text, name, too_fast_id, Outcome};

/// Most tries per request.
pub const MAX_TRIES: u32 = 3;
/// Time between tries of one request (s).
const RETRY_S: f64 = 1.0;
/// Resolution of the bisection after a refusal (µs): ArduPilot's intervals are whole ms.
const BISECT_US: u64 = 1_000;
/// ArduPilot's PID_TUNING (ardupilotmega.xml), requested by number.
pub const PID_TUNING: u32 = 194;
/// ArduPilot's EKF_STATUS_REPORT (ardupilotmega.xml), requested by number.
pub const EKF_STATUS_REPORT: u32 = 193;

/// The fast group, the leader first.
pub const FAST: [u32; 7] = [
    ids::HIGHRES_IMU,
    ids::ATTITUDE,
    ids::SERVO_OUTPUT_RAW,
    ids::ATTITUDE_TARGET,
    d::VFR_HUD_DATA::ID,
    PID_TUNING,
    d::CURRENT_MODE_DATA::ID,
];
/// The slow group, the leader first.
pub const SLOW: [u32; 5] = [
    EKF_STATUS_REPORT,
    d::EXTENDED_SYS_STATE_DATA::ID,
    d::NAV_CONTROLLER_OUTPUT_DATA::ID,
    d::SCALED_PRESSURE_DATA::ID,
    d::GLOBAL_POSITION_INT_DATA::ID,
];

/// The rates asked for (Hz).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rates {
    pub fast_hz: f64,
    pub slow_hz: f64,
    /// Below this rate a refused stream is given up.
    pub min_hz: f64,
}

impl Rates {
    fn interval_us(hz: f64) -> u64 {
        (1e6 / hz).round().max(1.0) as u64
    }
}

/// Why a stream was given up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GaveUp {
    /// Refused at every rate tried (leader) or at the group's granted rate (follower).
    Refused,
    /// No ACK after [`MAX_TRIES`] tries.
    NoAck,
}

/// Where one stream's request stands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum State {
    /// Not asked yet (a follower waits for its leader).
    Waiting,
    /// Asked at `interval_us`, `tries` times, the last at `sent_s` (s).
    InFlight {
        interval_us: u64,
        tries: u32,
        sent_s: f64,
    },
    Granted {
        interval_us: u64,
    },
    GaveUp(GaveUp),
}

#[derive(Debug, Clone, Copy)]
pub(super) struct Request {
    pub(super) id: u32,
    pub(super) slow: bool,
    pub(super) state: State,
    /// Longest interval refused (µs).
    pub(super) refused_us: Option<u64>,
    /// Shortest interval granted (µs).
    granted_us: Option<u64>,
    /// Asked at the leader's interval: a refusal gives it up.
    follower: bool,
    /// The autopilot said by STATUSTEXT that the request in flight is too fast.
    text_refused: bool,
}

/// Stream counts for the summary.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StreamCounts {
    pub granted: u64,
    pub given_up: u64,
    /// Granted interval of the fast / slow group's leader (µs; 0 = none).
    pub fast_interval_us: u64,
    pub slow_interval_us: u64,
    /// ArduPilot "too fast" STATUSTEXTs seen.
    pub too_fast_texts: u64,
}

/// The requests and whom they went to.
#[derive(Debug, Clone)]
pub struct Streams {
    requests: Vec<Request>,
    /// The request in flight (at most one; sent, not yet ACKed or timed out).
    order: Vec<usize>,
    target: Option<(u8, u8)>,
    announced: bool,
    too_fast_texts: u64,
}

impl Default for Streams {
    fn default() -> Self {
        let new = |id, slow| Request {
            id,
            slow,
            state: State::Waiting,
            refused_us: None,
            granted_us: None,
            follower: false,
            text_refused: false,
        };
        let requests = FAST
            .iter()
            .map(|&id| new(id, false))
            .chain(SLOW.iter().map(|&id| new(id, true)))
            .collect();
        Self {
            requests,
            order: Vec::with_capacity(FAST.len() + SLOW.len()),
            target: None,
            announced: false,
            too_fast_texts: 0,
        }
    }
}

impl Streams {
    /// An ACK with MAV_RESULT `result`: whether it was accepted, None if nothing was pending.
    pub fn on_ack(&mut self, result: u8, rates: &Rates) -> Option<bool> {
        while !self.order.is_empty() {
            let i = self.order.remove(0);
            if let State::InFlight { interval_us, .. } = self.requests[i].state {
                let ok = result == ids::RESULT_ACCEPTED;
                self.settle(i, interval_us, ok, rates);
                return Some(ok);
            }
        }
        None
    }

    /// A STATUSTEXT of the autopilot: ArduPilot's "Requested rate for message ID N too fast"
    /// marks N's request in flight as refused.
    pub fn on_text(&mut self, text: &str) {
        let Some(id) = too_fast_id(text) else {
            return;
        };
        self.too_fast_texts += 1;
        for r in self.requests.iter_mut() {
            if r.id == id && matches!(r.state, State::InFlight { sent_s, .. } if !sent_s.is_nan()) {
                r.text_refused = true;
            }
        }
    }

    /// The granted rate of message `id` (Hz), if granted.
    pub fn granted_hz(&self, id: u32) -> Option<f64> {
        self.requests
            .iter()
            .find(|r| r.id == id)
            .and_then(|r| match r.state {
                State::Granted { interval_us } => Some(1e6 / interval_us as f64),
                _ => None,
            })
    }

    /// Where message `id`'s request stands.
    pub fn state(&self, id: u32) -> Option<State> {
        self.requests.iter().find(|r| r.id == id).map(|r| r.state)
    }

    pub fn counts(&self) -> StreamCounts {
        let mut c = StreamCounts {
            too_fast_texts: self.too_fast_texts,
            ..StreamCounts::default()
        };
        for r in &self.requests {
            match r.state {
                State::Granted { .. } => c.granted += 1,
                State::GaveUp(_) => c.given_up += 1,
                _ => {}
            }
        }
        c.fast_interval_us = self.group_interval_us(false).unwrap_or(0);
        c.slow_interval_us = self.group_interval_us(true).unwrap_or(0);
        c
    }

    /// The requests due at `now_s` (s) to `target`; the outcome once all are settled.
    pub fn request(
        &mut self,
        now_s: f64,
        target: (u8, u8),
        rates: &Rates,
        out: &mut Vec<MavMessage>,
    ) -> Option<Outcome> {
        if self.target != Some(target) {
            *self = Self {
                target: Some(target),
                too_fast_texts: self.too_fast_texts,
                ..Self::default()
            };
        }
        for i in 0..self.requests.len() {
            self.retry_or_time_out(i, now_s, rates);
            if self.requests[i].state == State::Waiting {
                self.start(i, rates);
            }
            if let State::InFlight {
                interval_us,
                tries,
                sent_s,
            } = self.requests[i].state
            {
                if sent_s.is_nan() && self.order.is_empty() {
                    self.send(i, target, interval_us, tries, now_s, out);
                }
            }
        }
        self.outcome(rates)
    }

    /// A request in flight for `RETRY_S` without an ACK: again (marked for sending), or settled.
    fn retry_or_time_out(&mut self, i: usize, now_s: f64, rates: &Rates) {
        let r = self.requests[i];
        let State::InFlight {
            interval_us,
            tries,
            sent_s,
        } = r.state
        else {
            return;
        };
        if sent_s.is_nan() || now_s - sent_s < RETRY_S {
            return;
        }
        self.order.retain(|&k| k != i);
        if r.text_refused {
            self.settle(i, interval_us, false, rates);
        } else if tries < MAX_TRIES {
            self.requests[i].state = State::InFlight {
                interval_us,
                tries,
                sent_s: f64::NAN,
            };
        } else {
            self.requests[i].state = match r.granted_us {
                Some(g) => State::Granted { interval_us: g },
                None => State::GaveUp(GaveUp::NoAck),
            };
        }
    }

    fn send(
        &mut self,
        i: usize,
        target: (u8, u8),
        interval_us: u64,
        tries: u32,
        now_s: f64,
        out: &mut Vec<MavMessage>,
    ) {
        let r = &mut self.requests[i];
        r.state = State::InFlight {
            interval_us,
            tries: tries + 1,
            sent_s: now_s,
        };
        r.text_refused = false;
        self.order.push(i);
        if let Some(m) = mapping::set_message_interval(target, r.id, 1e6 / interval_us as f64) {
            out.push(m);
        }
    }

    /// The group's leader: its first request not given up.
    fn leader(&self, slow: bool) -> Option<usize> {
        self.requests
            .iter()
            .position(|r| r.slow == slow && !matches!(r.state, State::GaveUp(_)))
    }

    fn group_interval_us(&self, slow: bool) -> Option<u64> {
        match self.requests[self.leader(slow)?].state {
            State::Granted { interval_us } => Some(interval_us),
            _ => None,
        }
    }

    /// Ask a waiting request if it may go: the leader at the group's rate, a follower at the
    /// leader's granted interval.
    fn start(&mut self, i: usize, rates: &Rates) {
        let slow = self.requests[i].slow;
        let (interval_us, follower) = if self.leader(slow) == Some(i) {
            let hz = if slow { rates.slow_hz } else { rates.fast_hz };
            (Rates::interval_us(hz), false)
        } else {
            match self.group_interval_us(slow) {
                Some(g) => (g, true),
                None => return,
            }
        };
        let r = &mut self.requests[i];
        r.follower = follower;
        r.state = State::InFlight {
            interval_us,
            tries: 0,
            sent_s: f64::NAN,
        };
    }

    /// A result for request `i` asked at `interval_us`: the next step of its search.
    fn settle(&mut self, i: usize, interval_us: u64, ok: bool, rates: &Rates) {
        let r = &mut self.requests[i];
        r.text_refused = false;
        if ok {
            r.granted_us = Some(r.granted_us.map_or(interval_us, |g| g.min(interval_us)));
        } else {
            r.refused_us = Some(r.refused_us.map_or(interval_us, |x| x.max(interval_us)));
        }
        let floor_us = Rates::interval_us(rates.min_hz.min(if r.slow {
            rates.slow_hz
        } else {
            rates.fast_hz
        }));
        r.state = match next_interval(r.refused_us, r.granted_us, r.follower, floor_us) {
            Next::Ask(interval_us) => State::InFlight {
                interval_us,
                tries: 0,
                sent_s: f64::NAN,
            },
            Next::Granted(interval_us) => State::Granted { interval_us },
            Next::GiveUp => State::GaveUp(GaveUp::Refused),
        };
    }

    /// Once, when every request is settled.
    fn outcome(&mut self, rates: &Rates) -> Option<Outcome> {
        if self.announced
            || self
                .requests
                .iter()
                .any(|r| matches!(r.state, State::Waiting | State::InFlight { .. }))
        {
            return None;
        }
        self.announced = true;
        Some(outcome_of(&self.requests, rates))
    }
}

/// The next step of a search.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Next {
    Ask(u64),
    Granted(u64),
    GiveUp,
}

/// After the results so far (longest refused, shortest granted interval, µs): the next
/// interval to ask, or the end of the search (see the module doc).
fn next_interval(
    refused_us: Option<u64>,
    granted_us: Option<u64>,
    follower: bool,
    floor_us: u64,
) -> Next {
    match (refused_us, granted_us) {
        (_, Some(g)) if follower => Next::Granted(g),
        (None, Some(g)) => Next::Granted(g),
        (Some(r), Some(g)) if g > r + BISECT_US => {
            let mid = ((r + g) / 2).div_ceil(BISECT_US) * BISECT_US;
            if mid > r && mid < g {
                Next::Ask(mid)
            } else {
                Next::Granted(g)
            }
        }
        (_, Some(g)) => Next::Granted(g),
        (Some(_), None) if follower => Next::GiveUp,
        (Some(r), None) if r.saturating_mul(2) <= floor_us => Next::Ask(r * 2),
        (Some(r), None) if r < floor_us => Next::Ask(floor_us),
        _ => Next::GiveUp,
    }
}

#[cfg(test)]
mod tests;
