//! Stage 5 and the periodic reports: the companion's STATUSTEXT, event log, fault
//! declarations, heartbeat and FTC_* status messages.
//!
//! Inputs: per admitted sample, the supervisor transition (if any), the diagnosis in force and
//! the supervisor state at the sample's [`Time`] ([`Reports::step`]); notices from the other
//! stages ([`Reports::text`]); on each tick the latest results ([`Snapshot`]). Output: messages
//! in the stage's outbox, which the composition moves to its `out` right after each call.
//!
//! Contracts:
//! - every STATUSTEXT is also an [`Event`] (local time, time of the last admitted sample);
//!   a supervisor transition's event also names the state entered and the element;
//! - every change of the blamed element is an event (STATUSTEXT only on transitions);
//! - a declaration ([`Detection`]) is the first detection after NOMINAL, or while a fault is
//!   being handled, a fault of a unit (gyro / the moment side: a surface or a moment not
//!   isolated to one) not declared yet, which is also announced by STATUSTEXT;
//! - the event log keeps at most `MAX_EVENTS` (the oldest half goes when full) and
//!   [`MAX_DETECTIONS`] declarations (later ones are only counted);
//! - HEARTBEAT at 1 Hz, the status set at `status_rate_hz` (local time);
//! - repeating STATUSTEXT is rate-limited ([`repeats`]): telemetry losses and recoveries
//!   ([`Reports::telemetry`]) and any other text said again within
//!   `statustext_window_s` are counted (`statustext_suppressed`) and summarised once per
//!   window ([`Reports::flush_repeats`], on each tick); every held-back text is still an
//!   event. Texts of severity ≤ 4 are also logged at `warn` (stderr by default).

use super::{OutputMode, Stage, Time};
use crate::config::CompanionParams;
use crate::dialect::MavMessage;
use crate::mapping;
use mavftc_core::control::{ControlTerms, Reference};
use mavftc_core::diagnose::supervisor::{SupervisorState, Transition};
use mavftc_core::diagnose::{flags, Diagnosis, Element, FaultClass};
use mavftc_core::estimate::Estimate;
use mavftc_sitl::{Airframe, Vec3, MAX_SURFACES};

pub mod repeats;
pub use repeats::Telemetry;
use repeats::{Episodes, Repeats, Verdict};

/// A fault declaration: the diagnoser's first detection after NOMINAL, or a fault of another
/// unit (gyro vs surfaces) detected while an earlier one is still being handled.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Detection {
    /// Autopilot time of the gyro sample at which it was declared (s).
    pub sample_t_s: f64,
    /// What was blamed at that sample (e.g. `Stuck elevator_left`, `GyroBias gyro q`).
    pub blamed: String,
    /// FTC_FAULT_FLAGS bits at that sample.
    pub flags: u32,
}

/// Most [`Detection`]s kept (later ones are counted in `faults_declared` only).
pub const MAX_DETECTIONS: usize = 256;

/// Most events kept (the oldest half goes when full).
const MAX_EVENTS: usize = 10_000;

/// Events worth a line in the run summary.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// Local time (s since start).
    pub t_s: f64,
    /// Timestamp of the last gyro sample (s, autopilot clock), if any.
    pub sample_t_s: Option<f64>,
    pub text: String,
    /// Supervisor state entered, if this event is a transition.
    pub state: Option<SupervisorState>,
    pub element: Option<Element>,
}

/// Input of [`Reports::step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReportIn {
    pub transition: Option<Transition>,
    pub diag: Diagnosis,
    /// Supervisor state after this sample.
    pub state: SupervisorState,
}

/// The latest results of the stages, for the status reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Snapshot {
    pub est: Estimate,
    pub diag: Diagnosis,
    pub terms: ControlTerms,
    pub reference: Reference,
    /// Corrected rate setpoint (rad/s).
    pub setpoint: Vec3,
    /// Fraction of the last rate setpoint removed by the ±max_rate clamp (0..1).
    pub rate_clamp_frac: f64,
    /// Last admitted gyro (rad/s) and its time (µs).
    pub y: Vec3,
    pub t_us: u64,
    pub stale: bool,
    pub state: SupervisorState,
}

impl Default for Snapshot {
    fn default() -> Self {
        Self {
            est: Estimate::default(),
            diag: Diagnosis::default(),
            terms: ControlTerms::default(),
            reference: Reference::default(),
            setpoint: Vec3::zeros(),
            rate_clamp_frac: 0.0,
            y: Vec3::zeros(),
            t_us: 0,
            stale: true,
            state: SupervisorState::Nominal,
        }
    }
}

/// The counts kept by the reports stage.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReportCounts {
    pub status_sent: u64,
    pub statustext_sent: u64,
    pub faults_declared: u64,
    /// STATUSTEXTs held back as repeats (each still an event).
    pub statustext_suppressed: u64,
}

/// The reports stage.
pub struct Reports {
    airframe: Airframe,
    status_rate_hz: f64,
    counts: ReportCounts,
    events: Vec<Event>,
    detections: Vec<Detection>,
    outbox: Vec<MavMessage>,
    prev_detected: bool,
    /// Units declared since the last NOMINAL: `flags::ACTUATOR` for the moment side (surface
    /// or unisolated moment), `flags::GYRO` for the gyro.
    declared_units: u32,
    prev_element: Option<Element>,
    boot_s: f64,
    last_status_s: f64,
    last_heartbeat_s: f64,
    episodes: Episodes,
    repeats: Repeats,
}

impl Reports {
    pub fn new(airframe: Airframe, p: &CompanionParams) -> Self {
        Self {
            airframe,
            status_rate_hz: p.status_rate_hz,
            counts: ReportCounts::default(),
            events: Vec::new(),
            detections: Vec::new(),
            outbox: Vec::with_capacity(8),
            prev_detected: false,
            declared_units: 0,
            prev_element: None,
            boot_s: f64::NAN,
            last_status_s: f64::NEG_INFINITY,
            last_heartbeat_s: f64::NEG_INFINITY,
            episodes: Episodes::new(p.statustext_window_s, p.stale_timeout_s),
            repeats: Repeats::new(p.statustext_window_s),
        }
    }

    pub fn counts(&self) -> ReportCounts {
        self.counts
    }

    pub fn events(&self) -> &[Event] {
        &self.events
    }

    pub fn detections(&self) -> &[Detection] {
        &self.detections
    }

    pub fn take_log(&mut self) -> (Vec<Detection>, Vec<Event>) {
        (
            std::mem::take(&mut self.detections),
            std::mem::take(&mut self.events),
        )
    }

    /// Move the queued messages to `out`, in order.
    pub fn drain_into(&mut self, out: &mut Vec<MavMessage>) {
        out.append(&mut self.outbox);
    }

    /// The local time of the first message or tick is the companion's boot (for
    /// NAMED_VALUE_FLOAT's `time_boot_ms`).
    pub fn start(&mut self, now_s: f64) {
        if self.boot_s.is_nan() {
            self.boot_s = now_s;
        }
    }

    fn boot_ms(&self, now_s: f64) -> u32 {
        if self.boot_s.is_nan() {
            0
        } else {
            ((now_s - self.boot_s) * 1e3) as u32
        }
    }

    /// A STATUSTEXT and its event; a repeat within the window only the event ([`repeats`]).
    pub fn text(&mut self, now_s: f64, sample_t_s: Option<f64>, severity: u8, msg: String) {
        match self.repeats.on(now_s, severity, &msg) {
            Verdict::Send => self.send_text(now_s, sample_t_s, severity, msg),
            Verdict::Hold => self.hold(now_s, sample_t_s, msg),
        }
    }

    /// The supervisor put back to NOMINAL from `from` by the flight-phase gate (`why`): a
    /// transition STATUSTEXT and event like the supervisor's own ("FTC Compensating->Nominal:
    /// flight over"), so the event log's transitions follow the state.
    pub fn forced_nominal(
        &mut self,
        now_s: f64,
        sample_t_s: Option<f64>,
        from: SupervisorState,
        why: &str,
    ) {
        let to = SupervisorState::Nominal;
        self.text(
            now_s,
            sample_t_s,
            to.severity(),
            format!("FTC {from:?}->{to:?}: {why}"),
        );
        if let Some(e) = self.events.last_mut() {
            e.state = Some(to);
            e.element = None;
        }
    }

    /// A telemetry loss or recovery: said, or counted for the window's summary.
    pub fn telemetry(
        &mut self,
        now_s: f64,
        sample_t_s: Option<f64>,
        what: Telemetry,
        severity: u8,
        msg: String,
    ) {
        match self.episodes.on(now_s, what) {
            Verdict::Send => self.send_text(now_s, sample_t_s, severity, msg),
            Verdict::Hold => self.hold(now_s, sample_t_s, msg),
        }
    }

    /// The summaries of the windows ended by `now_s` (s), into the outbox.
    pub fn flush_repeats(&mut self, now_s: f64) {
        if let Some(text) = self.episodes.flush(now_s) {
            self.send_text(now_s, None, 4, text);
        }
        let mut texts = Vec::new();
        self.repeats.flush(now_s, &mut texts);
        for text in texts {
            self.send_text(now_s, None, 5, text);
        }
    }

    fn hold(&mut self, now_s: f64, sample_t_s: Option<f64>, msg: String) {
        self.counts.statustext_suppressed += 1;
        self.note(now_s, sample_t_s, format!("{msg} (repeat, not sent)"));
    }

    fn send_text(&mut self, now_s: f64, sample_t_s: Option<f64>, severity: u8, msg: String) {
        if severity <= 4 {
            tracing::warn!(severity, "{msg}");
        } else {
            tracing::info!(severity, "{msg}");
        }
        self.outbox.push(mapping::status_text(severity, &msg));
        self.note(now_s, sample_t_s, msg);
        self.counts.statustext_sent += 1;
    }

    /// An event without a STATUSTEXT (what cannot be said on the link, e.g. its loss).
    pub fn note(&mut self, now_s: f64, sample_t_s: Option<f64>, msg: String) {
        self.push_event(Event {
            t_s: now_s,
            sample_t_s,
            text: msg,
            state: None,
            element: None,
        });
    }

    fn push_event(&mut self, e: Event) {
        if self.events.len() >= MAX_EVENTS {
            self.events.drain(..MAX_EVENTS / 2);
        }
        self.events.push(e);
    }

    fn blamed(&self, element: Option<Element>, class: Option<FaultClass>) -> String {
        describe(&self.airframe, element, class.map(|c| format!("{c:?}")))
    }

    /// Count a declaration (see the module doc).
    fn declare(&mut self, d: &Diagnosis, state: SupervisorState, t: Time) {
        // Two units: the moment side (a surface, or a moment not isolated to one) and the gyro.
        // A verdict moving between ACTUATOR and ADDITIVE is isolation settling, not a new fault.
        const MOMENT: u32 = flags::ACTUATOR;
        if state == SupervisorState::Nominal && !d.detected {
            self.declared_units = 0;
        }
        let mut units = d.flags & flags::GYRO;
        if d.flags & (flags::ACTUATOR | flags::ADDITIVE) != 0 {
            units |= MOMENT;
        }
        let fresh = d.detected && !self.prev_detected;
        let another = d.detected && self.prev_detected && units & !self.declared_units != 0;
        self.prev_detected = d.detected;
        if !(fresh || another) {
            if d.detected {
                self.declared_units |= units;
            }
            return;
        }
        self.declared_units |= units;
        self.counts.faults_declared += 1;
        let blamed = self.blamed(d.element, d.class);
        if another {
            let text = format!("FTC new fault while handling another: {blamed}");
            self.text(t.now_s, Some(t.sample_s()), 2, text);
        }
        if self.detections.len() < MAX_DETECTIONS {
            self.detections.push(Detection {
                sample_t_s: t.sample_s(),
                blamed,
                flags: d.flags,
            });
        }
    }

    /// HEARTBEAT once a second (local time).
    pub fn heartbeat(&mut self, now_s: f64, out: &mut Vec<MavMessage>) {
        if now_s - self.last_heartbeat_s >= 1.0 {
            self.last_heartbeat_s = now_s;
            out.push(mapping::companion_heartbeat());
        }
    }

    /// Whether the status set is due at `now_s` ([`Reports::status`] restarts the period).
    pub fn status_due(&self, now_s: f64) -> bool {
        now_s - self.last_status_s >= 1.0 / self.status_rate_hz
    }

    /// The status set: FTC_STATUS, FTC_ACTUATOR_HEALTH, FTC_SENSOR_HEALTH, FTC_CONTROL and
    /// NAMED_VALUE_FLOAT FTC_STATE / FTC_RES / FTC_THR / FTC_FP / FTC_FQ / FTC_FR.
    pub fn status(
        &mut self,
        now_s: f64,
        mode: OutputMode,
        s: &Snapshot,
        out: &mut Vec<MavMessage>,
    ) {
        self.last_status_s = now_s;
        out.push(ftc_status(mode, s));
        out.push(actuator_health(self.airframe.n_surfaces(), s));
        out.push(sensor_health(s));
        out.push(mapping::ftc_control(&mapping::FtcControl {
            time_us: s.t_us,
            reference_rates_rad_s: s.reference.rates_rad_s,
            setpoint_rates_rad_s: s.setpoint,
            fault_compensation_rad_s2: s.terms.compensation_rad_s2,
            robust_term_rad_s2: s.terms.robust_rad_s2,
        }));
        let ms = self.boot_ms(now_s);
        let d = &s.diag;
        out.push(mapping::named_value(ms, "FTC_STATE", s.state as u8 as f64));
        out.push(mapping::named_value(ms, "FTC_RES", d.residual_norm));
        out.push(mapping::named_value(ms, "FTC_THR", d.threshold));
        out.push(mapping::named_value(ms, "FTC_FP", s.est.fault_rad_s2[0]));
        out.push(mapping::named_value(ms, "FTC_FQ", s.est.fault_rad_s2[1]));
        out.push(mapping::named_value(ms, "FTC_FR", s.est.fault_rad_s2[2]));
        self.counts.status_sent += 1;
    }
}

impl Stage for Reports {
    type In = ReportIn;
    type Out = ();

    fn step(&mut self, input: &ReportIn, t: Time) {
        if let Some(tr) = input.transition {
            let what = self.blamed(tr.element, tr.class);
            let text = format!("FTC {:?}->{:?}: {what}", tr.from, tr.to);
            self.text(t.now_s, Some(t.sample_s()), tr.to.severity(), text);
            if let Some(e) = self.events.last_mut() {
                e.state = Some(tr.to);
                e.element = tr.element;
            }
        }
        let d = input.diag;
        if d.element != self.prev_element {
            // Every change of the blamed element is an event (STATUSTEXT is only sent on
            // supervisor transitions); the demo reports the settled one.
            self.prev_element = d.element;
            let text = format!("blamed: {}", self.blamed(d.element, d.class));
            self.push_event(Event {
                t_s: t.now_s,
                sample_t_s: Some(t.sample_s()),
                text,
                state: None,
                element: d.element,
            });
        }
        self.declare(&d, input.state, t);
    }
}

fn ftc_status(mode: OutputMode, s: &Snapshot) -> MavMessage {
    let d = &s.diag;
    let mut fl = d.flags;
    if s.stale {
        fl |= flags::TELEMETRY_LOSS;
    }
    let output_mode = mapping::output_mode(match (mode, s.stale) {
        (OutputMode::Monitor, _) => mapping::OutputModeCode::Monitor,
        (_, true) => mapping::OutputModeCode::Inhibited,
        (OutputMode::Rates, false) => mapping::OutputModeCode::Rates,
        (OutputMode::Attitude, false) => mapping::OutputModeCode::Attitude,
    });
    let blamed = match d.element {
        Some(Element::Surface(i)) => i as i8,
        Some(Element::Gyro(a)) => 8 + a as i8,
        _ => -1,
    };
    mapping::ftc_status(&mapping::FtcStatus {
        time_us: s.t_us,
        fault_estimate_rad_s2: s.est.fault_rad_s2,
        residual_rad_s: s.est.residual_rad_s,
        residual_norm: d.residual_norm,
        residual_threshold: d.threshold,
        fault_flags: fl,
        state: s.state as u8,
        output_mode,
        blamed_element: blamed,
    })
}

fn actuator_health(n: usize, s: &Snapshot) -> MavMessage {
    let d = &s.diag;
    let mut eff = [f64::NAN; 8];
    let mut stuck = [f64::NAN; 8];
    let mut hf = [0u8; 8];
    for j in 0..n.min(MAX_SURFACES) {
        eff[j] = d.effectiveness[j];
        stuck[j] = d.stuck_rad[j];
        if d.element == Some(Element::Surface(j)) {
            hf[j] |= mapping::blamed_surface_health(d.class);
        }
    }
    mapping::actuator_health(&mapping::ActuatorHealth {
        time_us: s.t_us,
        effectiveness: eff,
        stuck_rad: stuck,
        health_flags: hf,
        surface_count: n as u8,
    })
}

fn sensor_health(s: &Snapshot) -> MavMessage {
    let d = &s.diag;
    let blamed_axis = match d.element {
        Some(Element::Gyro(a)) if a < 3 => Some(a),
        _ => None,
    };
    let sf = mapping::sensor_flags(blamed_axis, s.stale);
    mapping::sensor_health(&mapping::SensorHealth {
        time_us: s.t_us,
        gyro_bias_rad_s: d.gyro_bias_rad_s,
        corrected_rates_rad_s: s.y - d.gyro_bias_rad_s,
        flags: sf,
    })
}

/// Human text for an element and class.
pub fn describe(af: &Airframe, element: Option<Element>, class: Option<String>) -> String {
    let el = match element {
        Some(Element::Surface(i)) => af
            .surfaces
            .get(i)
            .map(|s| s.name.clone())
            .unwrap_or_else(|| format!("surface {i}")),
        Some(Element::Gyro(a)) => {
            format!("gyro {}", ["p", "q", "r"].get(a).copied().unwrap_or("?"))
        }
        Some(Element::Unknown) => "unisolated".into(),
        None => "no element".into(),
    };
    match class {
        Some(c) => format!("{c} {el}"),
        None => el,
    }
}
