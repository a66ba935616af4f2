//! The flight-phase gate: whether the detector may judge now.
//!
//! Input ([`PhaseIn`]): the pinned autopilot's latest HEARTBEAT armed flag, EXTENDED_SYS_STATE
//! landed state, VFR_HUD airspeed (m/s) and EKF_STATUS_REPORT flags, each with its age (s, on
//! the autopilot's clock, see `ingest::air`), at the sample's [`Time`] (only `sample_us`, the
//! autopilot clock, is used: the gate is deterministic under replay). Output ([`PhaseOut`]):
//! open or not, whether the estimators must restart now, and the open/close change to report.
//!
//! The conditions, all needed to judge (first failing one is the reason):
//! 1. armed (HEARTBEAT `base_mode & MAV_MODE_FLAG_SAFETY_ARMED`), heartbeat no older than
//!    `phase_stale_s`;
//! 2. not on the ground: EXTENDED_SYS_STATE `landed_state` ≠ ON_GROUND (TAKEOFF, LANDING, IN_AIR
//!    and UNDEFINED pass; the airspeed check covers a ground roll). An autopilot that never
//!    sends EXTENDED_SYS_STATE (ArduPlane) skips this check; once sent it must stay fresh;
//! 3. VFR_HUD airspeed ≥ `min_airspeed_m_s`, no older than `phase_stale_s`; without any
//!    VFR_HUD this fails ("no VFR_HUD airspeed") unless `min_airspeed_m_s` = 0, which disables
//!    the check;
//! 4. at least `min_height_m` above home, where GLOBAL_POSITION_INT is sent (`relative_alt`;
//!    skipped otherwise; 0 disables): near the ground the wheels touch and ground effect
//!    changes the moments (ArduPlane sends no EXTENDED_SYS_STATE, and its touch-down roll is
//!    above `min_airspeed_m_s`). Height above home, not above terrain: a field higher or
//!    lower than home shifts it;
//! 5. the EKF healthy, where EKF_STATUS_REPORT is sent (ArduPilot; skipped otherwise, PX4 does
//!    not send it): [`EKF_REQUIRED`] bits all set — attitude (1), horizontal velocity (2),
//!    vertical velocity (4), absolute vertical position (32) — and horizontal position,
//!    relative (8) or absolute (16); `EKF_UNINITIALIZED` (1024) clear; no older than
//!    `phase_stale_s`.
//!
//! Then the gate opens after `phase_settle_s` of all conditions true (sample time): the
//! take-off transient (rotation, climb-out at full throttle, wheels leaving the runway) is
//! over, and the estimators, restarted when the conditions came true (`restart`), have had as
//! long to converge: while settling ([`PhaseGate::conditions_hold`]) the estimator and the
//! diagnoser run (warm-up, `diagnosis.arm_s`, observers converging) with their outputs
//! discarded — no judgement, no report — so that the first sample of an open gate is judged
//! by converged stages, as after an in-flight start once `warmup_s` + `arm_s` have passed. A companion started with the vehicle already flying (the first values
//! it gets pass) opens at once, with a restart: there is no take-off to wait out, only the
//! diagnoser's `warmup_s`. Until a failing value is seen, a missing one ("no VFR_HUD", ...)
//! is not reported for `phase_stale_s` after the first sample (messages arrive in any order).
//!
//! A change of an external autopilot's flight mode (`custom_mode` of HEARTBEAT or CURRENT_MODE,
//! whichever came last; the built-in SITL's carries its control source instead and is not given to the gate) while open holds the
//! judgement for `phase_mode_settle_s` (sample time; 0 = never): the mode change's own
//! transient (an attitude, rate or throttle step the model's servo and thrust terms do not
//! follow) is the diagnoser's calibration ([`PhaseGate::conditions_hold`] true, not
//! [`PhaseGate::open`]); nothing restarts, nothing is reported, the supervisor keeps its state,
//! and a fault that persists is judged when it ends (a hard-over that starts with a mode change
//! is declared up to that long late).
//!
//! Reported once per change: [`Change::Armed`] when the gate opens, [`Change::Disarmed`] when
//! it closes (or, at start, when it is first found closed), with the [`Closed`] reason. The
//! reason of a closed gate may change silently ([`PhaseGate::reason`]).

use super::{Stage, Time};
use crate::config::CompanionParams;
use std::fmt;

/// MAV_LANDED_STATE_ON_GROUND.
pub const LANDED_ON_GROUND: u8 = 1;
/// EKF_STATUS_FLAGS that must all be set: ATTITUDE | VELOCITY_HORIZ | VELOCITY_VERT |
/// POS_VERT_ABS.
pub const EKF_REQUIRED: u16 = 1 | 2 | 4 | 32;
/// EKF_POS_HORIZ_REL | EKF_POS_HORIZ_ABS: one must be set.
pub const EKF_POS_HORIZ: u16 = 8 | 16;
/// EKF_UNINITIALIZED: must be clear.
pub const EKF_UNINITIALIZED: u16 = 1024;

/// The autopilot's flight mode as last seen: [`ModeWatch::changed`] tells a sample whose mode
/// differs from the previous one (the gate's mode settle, the hold reference's re-take).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ModeWatch(Option<u32>);

impl ModeWatch {
    /// Whether `mode` differs from the last one seen (None: unknown, never a change); then
    /// remember it.
    pub fn changed(&mut self, mode: Option<u32>) -> bool {
        let changed = matches!((self.0, mode), (Some(a), Some(b)) if a != b);
        if mode.is_some() {
            self.0 = mode;
        }
        changed
    }
}

/// A value and its age (s, autopilot clock).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fresh<T> {
    pub value: T,
    pub age_s: f64,
}

/// Input of [`PhaseGate::step`]: what the autopilot said, None if never.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PhaseIn {
    pub armed: Option<Fresh<bool>>,
    /// The autopilot's flight mode (`custom_mode` of the latest HEARTBEAT or CURRENT_MODE).
    pub mode: Option<u32>,
    /// Height above home (m, GLOBAL_POSITION_INT `relative_alt`).
    pub height_m: Option<Fresh<f64>>,
    pub landed_state: Option<Fresh<u8>>,
    pub airspeed_m_s: Option<Fresh<f64>>,
    pub ekf_flags: Option<Fresh<u16>>,
}

/// Why the detector may not judge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Closed {
    NoHeartbeat,
    Disarmed,
    OnGround,
    NoAirspeed,
    LowAirspeed {
        airspeed_m_s: f64,
        min_m_s: f64,
    },
    EkfUnhealthy {
        flags: u16,
    },
    /// A message that was sent is older than `phase_stale_s`.
    Stale(&'static str),
    /// The autopilot changed its flight mode less than `phase_mode_settle_s` ago.
    ModeChange,
    /// Lower than `min_height_m` above home: ground effect and ground contact.
    NearGround {
        height_m: f64,
        min_m: f64,
    },
}

impl Closed {
    /// A value not received yet (rather than one that fails).
    fn missing(&self) -> bool {
        matches!(self, Closed::NoHeartbeat | Closed::NoAirspeed)
    }
}

impl fmt::Display for Closed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Closed::NoHeartbeat => write!(f, "no armed flag"),
            Closed::Disarmed => write!(f, "disarmed"),
            Closed::OnGround => write!(f, "on ground"),
            Closed::NoAirspeed => write!(f, "no VFR_HUD airspeed"),
            Closed::LowAirspeed {
                airspeed_m_s,
                min_m_s,
            } => write!(f, "airspeed {airspeed_m_s:.1}<{min_m_s:.1} m/s"),
            Closed::EkfUnhealthy { flags } => write!(f, "EKF flags 0x{flags:04x}"),
            Closed::Stale(what) => write!(f, "{what} stale"),
            Closed::ModeChange => write!(f, "flight mode changed"),
            Closed::NearGround { height_m, min_m } => {
                write!(f, "{height_m:.1} m above home < {min_m:.1} m")
            }
        }
    }
}

/// A change to report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Change {
    Armed,
    Disarmed(Closed),
}

impl Change {
    /// The STATUSTEXT (at most 50 bytes).
    pub fn text(&self) -> String {
        match self {
            Change::Armed => "FTC: detector armed".into(),
            Change::Disarmed(r) => format!("FTC: detector disarmed: {r}"),
        }
    }
}

/// Output of [`PhaseGate::step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseOut {
    /// The detector may judge this sample.
    pub open: bool,
    /// The conditions just came true: restart the estimators now.
    pub restart: bool,
    pub change: Option<Change>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    /// Nothing reported yet, no failing value seen; since this sample time (µs).
    Undecided {
        since_us: u64,
    },
    Closed(Closed),
    /// All conditions true since this sample time (µs).
    Settling {
        since_us: u64,
        reason: Closed,
    },
    Open,
    /// Open, but the flight mode changed at this sample time (µs): not judged until
    /// `phase_mode_settle_s` has passed.
    ModeSettle {
        since_us: u64,
    },
}

/// The gate.
pub struct PhaseGate {
    min_airspeed_m_s: f64,
    min_height_m: f64,
    settle_s: f64,
    mode_settle_s: f64,
    stale_s: f64,
    state: Option<State>,
    mode: ModeWatch,
}

impl PhaseGate {
    pub fn new(p: &CompanionParams) -> Self {
        Self {
            min_airspeed_m_s: p.min_airspeed_m_s,
            min_height_m: p.min_height_m,
            settle_s: p.phase_settle_s,
            mode_settle_s: p.phase_mode_settle_s,
            stale_s: p.phase_stale_s,
            state: None,
            mode: ModeWatch::default(),
        }
    }

    /// Whether the detector may judge.
    pub fn open(&self) -> bool {
        self.state == Some(State::Open)
    }

    /// Whether all conditions hold (settling or open): the estimators and the diagnoser run
    /// (restarted when the conditions came true), judged only once [`PhaseGate::open`].
    pub fn conditions_hold(&self) -> bool {
        matches!(
            self.state,
            Some(State::Open | State::Settling { .. } | State::ModeSettle { .. })
        )
    }

    /// Why the gate is closed (None when open, or before the first sample).
    pub fn reason(&self) -> Option<Closed> {
        match self.state? {
            State::Closed(r) | State::Settling { reason: r, .. } => Some(r),
            State::Undecided { .. } => Some(Closed::NoHeartbeat),
            State::ModeSettle { .. } => Some(Closed::ModeChange),
            State::Open => None,
        }
    }

    /// The first failing condition, if any (see the module doc).
    pub fn check(&self, i: &PhaseIn) -> Result<(), Closed> {
        let fresh = |age_s: f64, what| {
            if age_s > self.stale_s {
                Err(Closed::Stale(what))
            } else {
                Ok(())
            }
        };
        let armed = i.armed.ok_or(Closed::NoHeartbeat)?;
        fresh(armed.age_s, "HEARTBEAT")?;
        if !armed.value {
            return Err(Closed::Disarmed);
        }
        if let Some(l) = i.landed_state {
            fresh(l.age_s, "EXTENDED_SYS_STATE")?;
            if l.value == LANDED_ON_GROUND {
                return Err(Closed::OnGround);
            }
        }
        if self.min_airspeed_m_s > 0.0 {
            let a = i.airspeed_m_s.ok_or(Closed::NoAirspeed)?;
            fresh(a.age_s, "VFR_HUD")?;
            if !(a.value >= self.min_airspeed_m_s) {
                return Err(Closed::LowAirspeed {
                    airspeed_m_s: a.value,
                    min_m_s: self.min_airspeed_m_s,
                });
            }
        }
        if let Some(h) = i.height_m.filter(|_| self.min_height_m > 0.0) {
            fresh(h.age_s, "GLOBAL_POSITION_INT")?;
            if !(h.value >= self.min_height_m) {
                return Err(Closed::NearGround {
                    height_m: h.value,
                    min_m: self.min_height_m,
                });
            }
        }
        if let Some(e) = i.ekf_flags {
            fresh(e.age_s, "EKF_STATUS_REPORT")?;
            let f = e.value;
            let healthy = f & EKF_REQUIRED == EKF_REQUIRED
                && f & EKF_POS_HORIZ != 0
                && f & EKF_UNINITIALIZED == 0;
            if !healthy {
                return Err(Closed::EkfUnhealthy { flags: f });
            }
        }
        Ok(())
    }
}

impl PhaseGate {
    /// The companion has just asked the autopilot for a new mode (its OFFBOARD request): the
    /// judgement is held as for a mode change the autopilot shows (which, without
    /// CURRENT_MODE, comes up to one HEARTBEAT period after the switch, the transient already
    /// under way). No effect unless
    /// open or settling after a mode change.
    pub fn hold_for_mode_request(&mut self, now_us: u64) {
        if self.mode_settle_s > 0.0
            && matches!(self.state, Some(State::Open | State::ModeSettle { .. }))
        {
            self.state = Some(State::ModeSettle { since_us: now_us });
        }
    }

    /// A mode change while open (or settling after one) with the conditions holding starts a
    /// mode settle; the mode is remembered either way.
    fn on_mode(&mut self, state: State, mode: Option<u32>, ok: bool, now_us: u64) -> State {
        let changed = self.mode.changed(mode);
        match state {
            State::Open | State::ModeSettle { .. } if changed && self.mode_settle_s > 0.0 && ok => {
                State::ModeSettle { since_us: now_us }
            }
            s => s,
        }
    }
}

impl Stage for PhaseGate {
    type In = PhaseIn;
    type Out = PhaseOut;

    fn step(&mut self, input: &PhaseIn, t: Time) -> PhaseOut {
        let now_us = t.sample_us;
        let verdict = self.check(input);
        let state = *self
            .state
            .get_or_insert(State::Undecided { since_us: now_us });
        let mut out = PhaseOut {
            open: false,
            restart: false,
            change: None,
        };
        let state = self.on_mode(state, input.mode, verdict.is_ok(), now_us);
        let settled =
            |since_us: u64| now_us.saturating_sub(since_us) as f64 * 1e-6 >= self.settle_s;
        let next = match (state, verdict) {
            (State::Undecided { .. }, Ok(())) => {
                out.restart = true;
                out.change = Some(Change::Armed);
                State::Open
            }
            (State::Undecided { since_us }, Err(r))
                if r.missing() && !settled_for(now_us, since_us, self.stale_s) =>
            {
                State::Undecided { since_us }
            }
            (State::Undecided { .. }, Err(r)) | (State::Open, Err(r)) => {
                out.change = Some(Change::Disarmed(r));
                State::Closed(r)
            }
            (State::Closed(r), Ok(())) => {
                out.restart = true;
                State::Settling {
                    since_us: now_us,
                    reason: r,
                }
            }
            (State::Closed(_), Err(r)) | (State::Settling { .. }, Err(r)) => State::Closed(r),
            (State::Settling { since_us, .. }, Ok(())) if settled(since_us) => {
                out.change = Some(Change::Armed);
                State::Open
            }
            (s @ State::Settling { .. }, Ok(())) => s,
            (State::Open, Ok(())) => State::Open,
            (State::ModeSettle { since_us }, Ok(()))
                if settled_for(now_us, since_us, self.mode_settle_s) =>
            {
                State::Open
            }
            (s @ State::ModeSettle { .. }, Ok(())) => s,
            (State::ModeSettle { .. }, Err(r)) => {
                out.change = Some(Change::Disarmed(r));
                State::Closed(r)
            }
        };
        // Settling for 0 s opens on the same sample.
        let next = match next {
            State::Settling { since_us, .. } if settled(since_us) => {
                out.change = Some(Change::Armed);
                State::Open
            }
            s => s,
        };
        self.state = Some(next);
        out.open = next == State::Open;
        out
    }
}

/// Whether `since_us` is at least `span_s` before `now_us` (µs).
fn settled_for(now_us: u64, since_us: u64, span_s: f64) -> bool {
    now_us.saturating_sub(since_us) as f64 * 1e-6 >= span_s
}

#[cfg(test)]
mod tests;
