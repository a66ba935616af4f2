//! Fault supervisor: the finite-state machine of operating modes fed by fault diagnosis
//! (in the spirit of seed 003 §2.2.2, whose onboard software switches working modes on the
//! diagnosed rudder health).
//!
//! Inputs per step: time `t_s` (s), the [`Diagnosis`], the authority shortfall (the fraction
//! of the virtual command the allocator could not attain, `‖v − B u‖ / ‖v‖`, dimensionless)
//! and `dt_s`. Output: at most one [`Transition`] per step, with its recorded [`Reason`].
//!
//! ```text
//! NOMINAL ──residual > threshold──▶ SUSPECT ──debounced detection──▶ CONFIRMED
//!    ▲                                 │ residual < exit_ratio·threshold for hold_s
//!    └─────────────────────────────────┘
//! CONFIRMED ──detection persists compensate_after_s and shortfall < degraded_enter──▶ COMPENSATING
//! CONFIRMED/COMPENSATING ──shortfall > degraded_enter for degraded_hold_s──▶ DEGRADED
//! DEGRADED ──shortfall < degraded_exit for degraded_hold_s──▶ COMPENSATING
//! CONFIRMED/COMPENSATING/DEGRADED ──no detection for recover_s──▶ NOMINAL
//! ```
//!
//! Hysteresis: every state is left on a different condition (or level) than the one that
//! entered it, and each condition must hold for its hold time. State values match the
//! dialect's `FTC_SUPERVISOR_STATE` (NOMINAL = 0 … DEGRADED = 4).

use super::debounce::held_for;
use super::params::{DiagnosisParams, TIME_EPS_S};
use super::{Diagnosis, Element, FaultClass};
use std::fmt;

/// Supervisor state; values as `FTC_SUPERVISOR_STATE`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum SupervisorState {
    Nominal = 0,
    Suspect = 1,
    Confirmed = 2,
    Compensating = 3,
    Degraded = 4,
}

impl SupervisorState {
    /// MAV_SEVERITY of a STATUSTEXT announcing this state:
    /// NOMINAL → 6 (INFO), SUSPECT → 4 (WARNING: nothing confirmed yet), CONFIRMED → 2
    /// (CRITICAL: a fault, not yet compensated), COMPENSATING → 3 (ERROR: a fault exists but is
    /// contained within the remaining authority), DEGRADED → 1 (ALERT: beyond the authority,
    /// action needed now — advise landing).
    pub fn severity(self) -> u8 {
        match self {
            SupervisorState::Nominal => 6,
            SupervisorState::Suspect => 4,
            SupervisorState::Confirmed => 2,
            SupervisorState::Compensating => 3,
            SupervisorState::Degraded => 1,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            SupervisorState::Nominal => "NOMINAL",
            SupervisorState::Suspect => "SUSPECT",
            SupervisorState::Confirmed => "CONFIRMED",
            SupervisorState::Compensating => "COMPENSATING",
            SupervisorState::Degraded => "DEGRADED",
        }
    }
}

impl fmt::Display for SupervisorState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Why a transition happened (values as measured when it fired).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reason {
    /// Residual above its threshold (rad/s², or the indicator's unit).
    ResidualAbove { residual: f64, threshold: f64 },
    /// Residual back below `exit_ratio` × threshold for `for_s`.
    ResidualBelow {
        residual: f64,
        threshold: f64,
        for_s: f64,
    },
    /// The diagnoser's debounced detection, after `for_s` in SUSPECT.
    Detected {
        for_s: f64,
        element: Option<Element>,
        class: Option<FaultClass>,
    },
    /// The detection persisted `for_s` with the shortfall below the DEGRADED level.
    Compensating { for_s: f64, shortfall: f64 },
    /// Unattained fraction above the DEGRADED level for `for_s`.
    AuthorityExceeded {
        shortfall: f64,
        limit: f64,
        for_s: f64,
    },
    /// Unattained fraction back below the exit level for `for_s`.
    AuthorityRecovered {
        shortfall: f64,
        limit: f64,
        for_s: f64,
    },
    /// No detection for `for_s`.
    Recovered { for_s: f64 },
}

fn element_text(e: &Option<Element>, c: &Option<FaultClass>) -> String {
    let el = match e {
        Some(Element::Surface(j)) => format!("surface {j}"),
        Some(Element::Gyro(a)) => format!("gyro {}", ["p", "q", "r"].get(*a).unwrap_or(&"?")),
        Some(Element::Unknown) => "unknown element".to_string(),
        None => "not isolated".to_string(),
    };
    match c {
        Some(c) => format!("{el} ({c:?})"),
        None => el,
    }
}

impl fmt::Display for Reason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Reason::ResidualAbove { residual, threshold } => write!(f, "residual {residual:.2} > {threshold:.2} rad/s²"),
            Reason::ResidualBelow { residual, threshold, for_s } => {
                write!(f, "residual {residual:.2} < {threshold:.2} rad/s² for {for_s:.2} s")
            }
            Reason::Detected { for_s, element, class } => {
                write!(f, "fault confirmed after {for_s:.2} s: {}", element_text(element, class))
            }
            Reason::Compensating { for_s, shortfall } => {
                write!(f, "fault compensated for {for_s:.2} s, {:.0} % of the command unattained", 100.0 * shortfall)
            }
            Reason::AuthorityExceeded { shortfall, limit, for_s } => write!(
                f,
                "{:.0} % of the command unattained > {:.0} % for {for_s:.2} s: beyond control authority",
                100.0 * shortfall,
                100.0 * limit
            ),
            Reason::AuthorityRecovered { shortfall, limit, for_s } => write!(
                f,
                "{:.0} % of the command unattained < {:.0} % for {for_s:.2} s",
                100.0 * shortfall,
                100.0 * limit
            ),
            Reason::Recovered { for_s } => write!(f, "no fault detected for {for_s:.2} s"),
        }
    }
}

/// One recorded transition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    pub t_s: f64,
    pub from: SupervisorState,
    pub to: SupervisorState,
    pub reason: Reason,
    pub element: Option<Element>,
    pub class: Option<FaultClass>,
}

impl fmt::Display for Transition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "t={:.3} s {} → {}: {}",
            self.t_s, self.from, self.to, self.reason
        )
    }
}

/// The state machine. No allocation.
#[derive(Debug, Clone)]
pub struct Supervisor {
    p: DiagnosisParams,
    state: SupervisorState,
    /// Time in the current state (s).
    in_state_s: f64,
    /// Time the current leave-condition has held (s).
    cond_s: f64,
    /// Time without detection (s).
    clear_s: f64,
    /// Time the DEGRADED enter condition has held (s).
    short_s: f64,
}

impl Supervisor {
    pub fn new(params: &DiagnosisParams) -> Self {
        Self {
            p: *params,
            state: SupervisorState::Nominal,
            in_state_s: 0.0,
            cond_s: 0.0,
            clear_s: 0.0,
            short_s: 0.0,
        }
    }

    pub fn state(&self) -> SupervisorState {
        self.state
    }

    /// MAV_SEVERITY of the current state (see [`SupervisorState::severity`]).
    pub fn severity(&self) -> u8 {
        self.state.severity()
    }

    pub fn reset(&mut self) {
        *self = Self::new(&self.p);
    }

    fn go(
        &mut self,
        t_s: f64,
        to: SupervisorState,
        reason: Reason,
        d: &Diagnosis,
    ) -> Option<Transition> {
        let from = self.state;
        self.state = to;
        self.in_state_s = 0.0;
        self.cond_s = 0.0;
        self.clear_s = 0.0;
        self.short_s = 0.0;
        Some(Transition {
            t_s,
            from,
            to,
            reason,
            element: d.element,
            class: d.class,
        })
    }

    /// Advance by `dt_s`; `authority_shortfall` = ‖unattained‖ / ‖v‖ (0 when v = 0; a
    /// non-finite value counts as 0, a negative one as 0).
    pub fn step(
        &mut self,
        t_s: f64,
        d: &Diagnosis,
        authority_shortfall: f64,
        dt_s: f64,
    ) -> Option<Transition> {
        use SupervisorState::*;
        let shortfall = if authority_shortfall.is_finite() {
            authority_shortfall.max(0.0)
        } else {
            0.0
        };
        self.in_state_s += dt_s;
        self.clear_s = held_for(self.clear_s, !d.detected, dt_s);
        match self.state {
            Nominal => self.from_nominal(t_s, d),
            Suspect => self.from_suspect(t_s, d, dt_s),
            Confirmed | Compensating | Degraded => {
                if self.clear_s >= self.p.recover_s - TIME_EPS_S {
                    let for_s = self.clear_s;
                    return self.go(t_s, Nominal, Reason::Recovered { for_s }, d);
                }
                if self.state != Degraded {
                    self.from_faulted(t_s, d, shortfall, dt_s)
                } else {
                    self.from_degraded(t_s, d, shortfall, dt_s)
                }
            }
        }
    }

    /// NOMINAL: a debounced detection confirms at once; a residual above its threshold is a
    /// suspicion.
    fn from_nominal(&mut self, t_s: f64, d: &Diagnosis) -> Option<Transition> {
        if d.detected {
            return self.go(t_s, SupervisorState::Confirmed, detected(0.0, d), d);
        }
        if d.residual_norm > d.threshold {
            let reason = Reason::ResidualAbove {
                residual: d.residual_norm,
                threshold: d.threshold,
            };
            return self.go(t_s, SupervisorState::Suspect, reason, d);
        }
        None
    }

    /// SUSPECT: the detection confirms; the residual below `exit_ratio` × threshold for
    /// `hold_s` (at least one step) falls back to NOMINAL.
    fn from_suspect(&mut self, t_s: f64, d: &Diagnosis, dt_s: f64) -> Option<Transition> {
        let p = self.p;
        if d.detected {
            let for_s = self.in_state_s;
            return self.go(t_s, SupervisorState::Confirmed, detected(for_s, d), d);
        }
        let low = d.residual_norm < p.exit_ratio * d.threshold;
        self.cond_s = held_for(self.cond_s, low, dt_s);
        // Leave SUSPECT on a lower level than the one that entered it, held.
        if self.cond_s >= p.hold_s.max(dt_s) - TIME_EPS_S {
            let for_s = self.cond_s;
            let thr = p.exit_ratio * d.threshold;
            let reason = Reason::ResidualBelow {
                residual: d.residual_norm,
                threshold: thr,
                for_s,
            };
            return self.go(t_s, SupervisorState::Nominal, reason, d);
        }
        None
    }

    /// CONFIRMED or COMPENSATING (not recovered): the shortfall above `degraded_enter` for
    /// `degraded_hold_s` degrades; in CONFIRMED, a detection that has lasted
    /// `compensate_after_s` with the shortfall at most `degraded_enter` is compensated.
    fn from_faulted(
        &mut self,
        t_s: f64,
        d: &Diagnosis,
        shortfall: f64,
        dt_s: f64,
    ) -> Option<Transition> {
        let p = self.p;
        self.short_s = held_for(self.short_s, shortfall > p.degraded_enter, dt_s);
        if self.short_s >= p.degraded_hold_s - TIME_EPS_S {
            let reason = Reason::AuthorityExceeded {
                shortfall,
                limit: p.degraded_enter,
                for_s: self.short_s,
            };
            return self.go(t_s, SupervisorState::Degraded, reason, d);
        }
        if self.state == SupervisorState::Confirmed
            && d.detected
            && self.in_state_s >= p.compensate_after_s - TIME_EPS_S
            && shortfall <= p.degraded_enter
        {
            let for_s = self.in_state_s;
            let reason = Reason::Compensating { for_s, shortfall };
            return self.go(t_s, SupervisorState::Compensating, reason, d);
        }
        None
    }

    /// DEGRADED (not recovered): the shortfall below `degraded_exit` for `degraded_hold_s`
    /// returns to COMPENSATING.
    fn from_degraded(
        &mut self,
        t_s: f64,
        d: &Diagnosis,
        shortfall: f64,
        dt_s: f64,
    ) -> Option<Transition> {
        let p = self.p;
        self.cond_s = held_for(self.cond_s, shortfall < p.degraded_exit, dt_s);
        if self.cond_s >= p.degraded_hold_s - TIME_EPS_S {
            let reason = Reason::AuthorityRecovered {
                shortfall,
                limit: p.degraded_exit,
                for_s: self.cond_s,
            };
            return self.go(t_s, SupervisorState::Compensating, reason, d);
        }
        None
    }
}

/// The reason of a confirmation after `for_s` (s) in the previous state.
fn detected(for_s: f64, d: &Diagnosis) -> Reason {
    Reason::Detected {
        for_s,
        element: d.element,
        class: d.class,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn diag(res: f64, detected: bool) -> Diagnosis {
        Diagnosis {
            residual_norm: res,
            threshold: 0.3,
            detected,
            element: detected.then_some(Element::Surface(2)),
            class: detected.then_some(FaultClass::Stuck),
            ..Default::default()
        }
    }

    #[test]
    fn full_cycle_with_reasons() {
        let p = DiagnosisParams::default();
        let mut s = Supervisor::new(&p);
        let dt = 0.01;
        let mut log = Vec::new();
        let mut t = 0.0;
        let mut run =
            |s: &mut Supervisor, n: usize, d: Diagnosis, short: f64, log: &mut Vec<Transition>| {
                for _ in 0..n {
                    t += dt;
                    if let Some(tr) = s.step(t, &d, short, dt) {
                        log.push(tr);
                    }
                }
            };
        run(&mut s, 10, diag(0.1, false), 0.0, &mut log);
        assert!(log.is_empty());
        run(&mut s, 3, diag(0.42, false), 0.0, &mut log);
        assert_eq!(s.state(), SupervisorState::Suspect);
        assert_eq!(log[0].reason.to_string(), "residual 0.42 > 0.30 rad/s²");
        run(&mut s, 2, diag(0.45, true), 0.0, &mut log);
        assert_eq!(s.state(), SupervisorState::Confirmed);
        assert!(
            log[1].reason.to_string().contains("surface 2 (Stuck)"),
            "{}",
            log[1].reason
        );
        run(&mut s, 30, diag(0.45, true), 0.05, &mut log);
        assert_eq!(s.state(), SupervisorState::Compensating);
        run(&mut s, 60, diag(0.45, true), 0.4, &mut log);
        assert_eq!(s.state(), SupervisorState::Degraded);
        assert!(log
            .last()
            .unwrap()
            .reason
            .to_string()
            .contains("beyond control authority"));
        // Between exit and enter levels: stays DEGRADED (hysteresis).
        run(&mut s, 100, diag(0.45, true), 0.15, &mut log);
        assert_eq!(s.state(), SupervisorState::Degraded);
        run(&mut s, 60, diag(0.45, true), 0.05, &mut log);
        assert_eq!(s.state(), SupervisorState::Compensating);
        run(&mut s, 250, diag(0.1, false), 0.0, &mut log);
        assert_eq!(s.state(), SupervisorState::Nominal);
        let states: Vec<u8> = log.iter().map(|t| t.to as u8).collect();
        assert_eq!(states, vec![1, 2, 3, 4, 3, 0]);
        for w in log.windows(2) {
            assert_eq!(w[0].to, w[1].from);
        }
    }

    #[test]
    fn suspect_falls_back_only_below_the_exit_level() {
        let p = DiagnosisParams::default();
        let mut s = Supervisor::new(&p);
        s.step(0.0, &diag(0.4, false), 0.0, 0.01);
        assert_eq!(s.state(), SupervisorState::Suspect);
        // 0.27 is below the threshold but above 0.8 × 0.3: stays SUSPECT.
        for k in 0..100 {
            s.step(0.01 * k as f64, &diag(0.27, false), 0.0, 0.01);
        }
        assert_eq!(s.state(), SupervisorState::Suspect);
        let mut tr = None;
        for k in 0..10 {
            tr = tr.or(s.step(1.0 + 0.01 * k as f64, &diag(0.1, false), 0.0, 0.01));
        }
        assert_eq!(tr.unwrap().to, SupervisorState::Nominal);
    }

    #[test]
    fn severities_and_values() {
        assert_eq!(SupervisorState::Nominal as u8, 0);
        assert_eq!(SupervisorState::Degraded as u8, 4);
        assert_eq!(SupervisorState::Nominal.severity(), 6);
        assert_eq!(SupervisorState::Suspect.severity(), 4);
        assert_eq!(SupervisorState::Degraded.severity(), 1);
    }
}
