//! Source pinning: which (system, component) is the autopilot.
//!
//! Inputs: vehicle HEARTBEATs and the sender of each telemetry message, with the local time
//! `now_s` (s). Output: whether a message's sender is the autopilot, and the notices to
//! announce (STATUSTEXT severity, text).
//!
//! Contracts:
//! - the autopilot is `companion.autopilot_system_id` / `autopilot_component_id` (0 = any);
//! - a vehicle HEARTBEAT from a sender the configuration allows makes it a *candidate* (at
//!   most [`MAX_CANDIDATES`] at a time; more are ignored and counted as foreign heartbeats);
//!   the first candidate whose gyro telemetry arrives within `pin_confirm_s` of its first
//!   heartbeat is *pinned* and announced; a candidate without gyro telemetry in that time is
//!   released (counted) and may become a candidate again with a later heartbeat;
//! - once pinned, the autopilot never changes for the life of the companion; telemetry from
//!   any other system or component is counted by cause (system, component) and ignored;
//! - a vehicle HEARTBEAT from anyone else once pinned, or from a sender the configuration
//!   excludes, is counted and reported by STATUSTEXT once per sender (the first
//!   [`MAX_REPORTED`] senders; later ones are only counted).

use crate::mapping::AutopilotKind;

/// Most candidate autopilots waiting for their telemetry at a time.
pub const MAX_CANDIDATES: usize = 4;
/// Most distinct foreign heartbeat senders reported by STATUSTEXT (the rest are counted).
pub const MAX_REPORTED: usize = 8;

/// A sender and the autopilot kind its heartbeat declared.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Source {
    pub sys: u8,
    pub comp: u8,
    pub kind: AutopilotKind,
}

/// What a telemetry message's sender is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sender {
    /// The pinned autopilot.
    Autopilot,
    /// A candidate (heartbeat seen, not yet pinned).
    Candidate,
    /// Nothing pinned and no vehicle heartbeat at all (yet).
    Unknown,
    /// Another system than the autopilot's (before the pinning: than the oldest candidate's,
    /// and not a candidate).
    WrongSystem,
    /// The autopilot's (oldest candidate's) system but another component.
    WrongComponent,
}

/// Counts of the pinning (added to the companion's counters).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PinCounts {
    /// Vehicle heartbeats from a sender that is not (and cannot become) the autopilot.
    pub foreign_heartbeats: u64,
    /// Candidates released for want of gyro telemetry within `pin_confirm_s`.
    pub candidates_released: u64,
}

#[derive(Debug, Clone, Copy)]
struct Candidate {
    src: Source,
    since_s: f64,
}

/// The pinning state.
#[derive(Debug, Clone)]
pub struct Pin {
    /// Configured (system, component); 0 = any.
    filter: (u8, u8),
    confirm_s: f64,
    pinned: Option<Source>,
    candidates: Vec<Candidate>,
    reported: Vec<(u8, u8)>,
    pub counts: PinCounts,
}

impl Pin {
    pub fn new(system_id: u8, component_id: u8, confirm_s: f64) -> Self {
        Self {
            filter: (system_id, component_id),
            confirm_s,
            pinned: None,
            candidates: Vec::with_capacity(MAX_CANDIDATES),
            reported: Vec::with_capacity(MAX_REPORTED),
            counts: PinCounts::default(),
        }
    }

    /// The pinned autopilot.
    pub fn pinned(&self) -> Option<Source> {
        self.pinned
    }

    /// The autopilot, else the oldest candidate: whom to ask for streams, whose id to use.
    pub fn primary(&self) -> Option<(u8, u8)> {
        self.pinned
            .or_else(|| self.candidates.first().map(|c| c.src))
            .map(|s| (s.sys, s.comp))
    }

    fn allowed(&self, sys: u8, comp: u8) -> bool {
        (self.filter.0 == 0 || self.filter.0 == sys)
            && (self.filter.1 == 0 || self.filter.1 == comp)
    }

    /// Release the candidates whose telemetry did not come within `pin_confirm_s`.
    pub fn expire(&mut self, now_s: f64) {
        let before = self.candidates.len();
        let window = self.confirm_s;
        self.candidates.retain(|c| now_s - c.since_s <= window);
        self.counts.candidates_released += (before - self.candidates.len()) as u64;
    }

    /// A vehicle HEARTBEAT from `src` at `now_s`; the notice to announce, if any.
    pub fn on_heartbeat(&mut self, src: Source, now_s: f64) -> Option<(u8, String)> {
        self.expire(now_s);
        let (sys, comp) = (src.sys, src.comp);
        if let Some(p) = self.pinned {
            if (p.sys, p.comp) == (sys, comp) {
                return None;
            }
            return self.foreign(sys, comp, || {
                format!("autopilot is sys {} comp {}", p.sys, p.comp)
            });
        }
        if !self.allowed(sys, comp) {
            let filter = self.filter;
            return self.foreign(sys, comp, || {
                format!("configured sys {} comp {}", filter.0, filter.1)
            });
        }
        let known = self
            .candidates
            .iter()
            .any(|c| (c.src.sys, c.src.comp) == (sys, comp));
        if !known {
            if self.candidates.len() < MAX_CANDIDATES {
                self.candidates.push(Candidate {
                    src,
                    since_s: now_s,
                });
            } else {
                self.counts.foreign_heartbeats += 1;
            }
        }
        None
    }

    /// Count a foreign heartbeat; report its sender once (the reason is only written then).
    fn foreign(&mut self, sys: u8, comp: u8, why: impl FnOnce() -> String) -> Option<(u8, String)> {
        self.counts.foreign_heartbeats += 1;
        if self.reported.contains(&(sys, comp)) || self.reported.len() >= MAX_REPORTED {
            return None;
        }
        self.reported.push((sys, comp));
        Some((
            4,
            format!("mavftc: ignoring vehicle sys {sys} comp {comp} ({})", why()),
        ))
    }

    /// Who sent a telemetry message (not counted here).
    pub fn sender(&self, sys: u8, comp: u8, now_s: f64) -> Sender {
        if self.pinned.is_none() && self.candidate(sys, comp, now_s).is_some() {
            return Sender::Candidate;
        }
        match (self.pinned.is_some(), self.primary()) {
            (true, Some(p)) if p == (sys, comp) => Sender::Autopilot,
            (_, Some(p)) if p.0 != sys => Sender::WrongSystem,
            (_, Some(_)) => Sender::WrongComponent,
            (_, None) => Sender::Unknown,
        }
    }

    fn candidate(&self, sys: u8, comp: u8, now_s: f64) -> Option<Source> {
        self.candidates
            .iter()
            .find(|c| (c.src.sys, c.src.comp) == (sys, comp) && now_s - c.since_s <= self.confirm_s)
            .map(|c| c.src)
    }

    /// Gyro telemetry from candidate (`sys`, `comp`): pin it; the announcement.
    pub fn confirm(&mut self, sys: u8, comp: u8, now_s: f64) -> Option<(u8, String)> {
        let src = self.candidate(sys, comp, now_s)?;
        self.pinned = Some(src);
        self.candidates.clear();
        Some((6, found_text(src.kind, sys, comp)))
    }
}

fn found_text(autopilot: AutopilotKind, sys: u8, comp: u8) -> String {
    let name = match autopilot {
        AutopilotKind::Px4 => "PX4",
        AutopilotKind::ArduPilot => "ArduPilot",
        AutopilotKind::MavftcSitl => "mavftc SITL",
        AutopilotKind::Other => "generic autopilot",
    };
    format!("mavftc: found {name} (sys {sys} comp {comp})")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn src(sys: u8, comp: u8) -> Source {
        Source {
            sys,
            comp,
            kind: AutopilotKind::Other,
        }
    }

    #[test]
    fn the_first_candidate_with_telemetry_is_pinned_and_never_switched() {
        let mut p = Pin::new(0, 0, 2.0);
        assert_eq!(p.on_heartbeat(src(2, 1), 0.0), None);
        assert_eq!(p.on_heartbeat(src(1, 1), 0.1), None);
        assert_eq!(p.primary(), Some((2, 1)));
        assert_eq!(p.sender(1, 1, 0.2), Sender::Candidate);
        assert_eq!(p.sender(3, 1, 0.2), Sender::WrongSystem);
        assert_eq!(p.sender(2, 7, 0.2), Sender::WrongComponent);
        let found = p.confirm(1, 1, 0.2).unwrap();
        assert!(found.1.contains("sys 1 comp 1"), "{found:?}");
        assert_eq!(p.primary(), Some((1, 1)));
        assert_eq!(p.sender(2, 1, 0.3), Sender::WrongSystem);
        assert_eq!(p.sender(1, 99, 0.3), Sender::WrongComponent);
        // A conflicting heartbeat: reported once, counted each time, never switched.
        let n = p.on_heartbeat(src(2, 1), 1.0).unwrap();
        assert!(n.1.contains("ignoring vehicle sys 2 comp 1"), "{n:?}");
        assert_eq!(p.on_heartbeat(src(2, 1), 2.0), None);
        assert_eq!(p.counts.foreign_heartbeats, 2);
        assert_eq!(p.confirm(2, 1, 2.0), None);
        assert_eq!(p.pinned().map(|s| (s.sys, s.comp)), Some((1, 1)));
    }

    #[test]
    fn a_candidate_without_telemetry_is_released() {
        let mut p = Pin::new(0, 0, 2.0);
        p.on_heartbeat(src(2, 1), 0.0);
        assert_eq!(p.sender(5, 1, 2.5), Sender::WrongSystem);
        assert_eq!(p.confirm(2, 1, 2.5), None);
        p.expire(2.5);
        assert_eq!(p.counts.candidates_released, 1);
        assert_eq!(p.primary(), None);
        assert_eq!(p.sender(2, 1, 2.5), Sender::Unknown);
        // A later heartbeat makes it a candidate again.
        p.on_heartbeat(src(2, 1), 3.0);
        assert!(p.confirm(2, 1, 3.1).is_some());
    }

    #[test]
    fn the_configured_ids_are_the_only_candidates() {
        let mut p = Pin::new(1, 1, 2.0);
        let n = p.on_heartbeat(src(2, 1), 0.0).unwrap();
        assert!(n.1.contains("configured sys 1 comp 1"), "{n:?}");
        assert!(p.on_heartbeat(src(1, 2), 0.0).is_some());
        assert_eq!(p.primary(), None);
        p.on_heartbeat(src(1, 1), 0.0);
        assert!(p.confirm(1, 1, 0.1).is_some());
        assert_eq!(p.counts.foreign_heartbeats, 2);
    }

    #[test]
    fn candidates_and_reports_are_bounded() {
        let mut p = Pin::new(0, 0, 2.0);
        for s in 1..=10 {
            p.on_heartbeat(src(s, 1), 0.0);
        }
        assert_eq!(p.counts.foreign_heartbeats, (10 - MAX_CANDIDATES) as u64);
        p.confirm(1, 1, 0.1);
        let notices = (0..=255u8)
            .filter_map(|s| p.on_heartbeat(src(s, 7), 0.2))
            .count();
        assert_eq!(notices, MAX_REPORTED);
    }
}
