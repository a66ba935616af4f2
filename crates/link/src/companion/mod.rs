//! The companion's logic, free of I/O and clocks (sans-IO): decoded MAVLink messages in,
//! MAVLink messages out, as a pipeline of named stages composed by [`Companion`].
//!
//! Inputs: decoded messages ([`Inbound`]) with the local monotonic time `now_s` (s) at which
//! they arrived, used only for staleness and report pacing, and periodic
//! [`Companion::on_tick`] calls. Estimation runs on the messages' own timestamps
//! (`time_usec` / `time_boot_ms`), never on arrival time. Outputs: messages appended to the
//! caller's `out` vector, in the order the stages produce them. Units: rad, rad/s, rad/s², s;
//! body FRD.
//!
//! # The stage shape
//!
//! Every stage is a struct implementing [`Stage`]: one `step(&mut self, input, t) -> output`
//! with a named input and output type in the stage's file and the explicit [`Time`] of the
//! sample (arrival time, sample timestamp, `dt` from the timestamps). No stage reads a clock.
//! Stages that keep state across a gap reset have a `reset`. Two stages also face the link
//! outside the per-sample path: [`ingest::Ingest`] takes in the other messages
//! (`observe`) and does the periodic stream requests and staleness check; [`reports::Reports`]
//! does the periodic heartbeat and status set. The reports stage is the one sink for
//! STATUSTEXT and the event log: its messages wait in its outbox until the composition moves
//! them to `out` (at once, so the order in `out` is the order of the steps). Results flow
//! between stages only through [`Companion`], which holds the latest ones for the reports.
//!
//! # One gyro sample through the stages
//!
//! 1. [`ingest`] (`ingest.rs`): messages other than gyro samples update the latest servo
//!    outputs (mapped to deflections through the airframe's servo calibration), attitude and
//!    autopilot rate target, pin the autopilot (configured ids, or the first vehicle heartbeat
//!    followed by its gyro telemetry; never switched) and settle the stream requests' ACKs.
//!    A gyro sample (HIGHRES_IMU preferred, then SCALED_IMU, then ATTITUDE rates) is admitted
//!    or dropped: from a sender without a vehicle heartbeat or other than the pinned
//!    autopilot, from a worse source than one seen within 1 s, a duplicate timestamp or an
//!    older one are counted and dropped; a gap longer than `gap_reset_s` (or an autopilot
//!    reboot) asks for a reset of the estimators. The admitted sample carries its [`Time`]
//!    (`dt` = 0 after a reset); servo outputs and attitude further than `max_sample_age_s`
//!    from it are withheld (counted).
//!    The sample then passes the flight-phase gate [`phase`] (`phase.rs`): armed, not on the
//!    ground, above `min_airspeed_m_s`, EKF healthy, for `phase_settle_s`; when its conditions
//!    come true the estimator and diagnoser restart, when it closes the diagnosis is cleared
//!    and the supervisor goes back to NOMINAL; each opening and closing is said once by
//!    STATUSTEXT ("FTC: detector armed" / "FTC: detector disarmed: <reason>"). While it is
//!    closed the estimator keeps running (it restarts on the way back) and stages 3–5 are held:
//!    no judgement, no declaration; FTC_STATUS then shows `residual_threshold` = +Inf.
//! 2. [`estimator`] (`estimator.rs`), only with servo outputs of that age: the surface
//!    deflections pass through the airframe's actuator model, then the configured fault
//!    estimator (`companion.estimator`) on the airframe model gives f̂; without them it holds.
//! 3. [`diagnoser`] (`diagnoser.rs`): after `warmup_s` from a start or reset, the configured
//!    diagnoser (`companion.diagnoser`) turns f̂ into a [`Diagnosis`]; before that, and while
//!    the attitude is too old, the last one is held.
//! 4. [`supervisor`] (`supervisor.rs`): the supervisor state machine advances on the
//!    diagnosis and the authority shortfall seen beside the autopilot.
//! 5. [`reports`] (`reports.rs`): STATUSTEXT for a supervisor transition, an event for a
//!    change of the blamed element, a [`Detection`] for a fault declaration.
//! 6. [`reference`] (`reference.rs`): the rate reference — the autopilot's own demand in
//!    `monitor` (ATTITUDE_TARGET, else PID_TUNING, else NAV_CONTROLLER_OUTPUT, else the gyro), the scripted seed-000 profile or an attitude hold (started at engagement)
//!    in `rates`/`attitude`.
//! 7. [`control_law`] (`control_law.rs`): the rate-loop observer estimates `f_cl` of the
//!    autopilot's closed inner loop `ẋ = (x_sp − x)/τ + f_cl`, seed 000's law (eq. 23/25) on
//!    that model and its pseudo-inverse give the corrected rate setpoint
//!    `x_sp = x + τ (ẋ_r − λ1 e − λ2 ∫e − f̂_cl − u_rc)`, limited to ±`max_rate_rad_s`; `x` is the
//!    gyro less the diagnosed bias of an axis declared faulty.
//! 8. [`output`] (`output.rs`): in `rates`/`attitude` the setpoint goes out at once
//!    (SET_ATTITUDE_TARGET, preceded by the OFFBOARD request once `engage` is due); in
//!    `monitor` nothing is sent.
//!
//! Periodically ([`Companion::on_tick`]): HEARTBEAT (1 Hz), SET_MESSAGE_INTERVAL requests
//! (backed off to the granted rate, the outcome said once: [`ingest::streams`]), staleness
//! (STATUSTEXT on telemetry loss; repeats summarised per window by [`reports`]), and the
//! FTC_STATUS / FTC_ACTUATOR_HEALTH / FTC_SENSOR_HEALTH / FTC_CONTROL / NAMED_VALUE_FLOAT
//! reports at `status_rate_hz` ([`reports`]).

use super::dialect::MavMessage;
use super::mapping::{AutopilotKind, Inbound};
use super::transport::LinkEvent;
use crate::config::Config;
use mavftc_core::build::BuildError;
use mavftc_core::diagnose::supervisor::SupervisorState;
use mavftc_sitl::{Airframe, Vec3};

pub mod control_law;
pub mod diagnoser;
pub mod estimator;
pub mod ingest;
pub mod output;
pub mod params;
pub mod phase;
pub mod reference;
pub mod reports;
pub mod supervisor;

use control_law::{LawIn, RateLaw};
use diagnoser::{DiagnoserIn, DiagnoserStage};
use estimator::{EstimatorIn, SurfaceEstimator};
use ingest::air::{AirData, DensitySource};
use mavftc_core::model::FlightCondition;
use ingest::{Admitted, GyroIn, Ingest, Observed};
use output::{Output, OutputIn};
use params::{MapOutcome, ParamsStage};
use phase::{Change, Closed, PhaseGate, PhaseOut};
use reference::{MonitorSource, ReferenceIn, ReferenceStage, REFERENCE_MAX_AGE_S};
use reports::{ReportIn, Reports, Snapshot};
use supervisor::{SupervisorIn, SupervisorStage};

pub use reports::{describe, Detection, Event, MAX_DETECTIONS};

/// The explicit time of one step: no stage reads a clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Time {
    /// Local monotonic time at which the sample arrived (s); staleness and pacing only.
    pub now_s: f64,
    /// The sample's own timestamp (µs, autopilot clock).
    pub sample_us: u64,
    /// Time since the previous admitted sample (s, from the timestamps); 0 after a reset.
    pub dt_s: f64,
}

impl Time {
    /// The sample's timestamp in seconds.
    pub fn sample_s(&self) -> f64 {
        self.sample_us as f64 * 1e-6
    }
}

/// One stage of the pipeline: a named input, a named output and the explicit time.
pub trait Stage {
    type In;
    type Out;
    fn step(&mut self, input: &Self::In, t: Time) -> Self::Out;
}

/// What the companion may command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum OutputMode {
    /// Observe and report; never command the vehicle.
    Monitor,
    /// Body-rate setpoints (PX4 OFFBOARD, ArduCopter GUIDED/GUIDED_NOGPS, our SITL).
    Rates,
    /// Attitude quaternion setpoints (ArduPlane GUIDED ignores body rates).
    Attitude,
}

/// Counters for the summary.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Counters {
    pub gyro_samples: u64,
    pub before_heartbeat: u64,
    pub duplicates: u64,
    pub out_of_order: u64,
    pub gap_resets: u64,
    pub rejected_values: u64,
    /// Telemetry from another sender than the autopilot once pinned (the sum of the next two).
    pub wrong_target: u64,
    /// ... from another system.
    pub wrong_system: u64,
    /// ... from the autopilot's system but another component.
    pub wrong_component: u64,
    /// Vehicle heartbeats of a sender that is not (cannot become) the autopilot.
    pub foreign_heartbeats: u64,
    /// Candidate autopilots released for want of gyro telemetry within `pin_confirm_s`.
    pub candidates_released: u64,
    /// Gyro samples whose servo outputs were older than `max_sample_age_s` (estimator held).
    pub stale_servo: u64,
    /// Gyro samples whose attitude was older than `max_sample_age_s` (diagnosis held).
    pub stale_attitude: u64,
    pub superseded_source: u64,
    pub setpoints_sent: u64,
    pub status_sent: u64,
    pub statustext_sent: u64,
    pub telemetry_losses: u64,
    pub faults_declared: u64,
    pub interval_acks_accepted: u64,
    pub interval_acks_refused: u64,
    /// Streams granted / given up (refused at every rate down to the floor, or never ACKed).
    pub streams_granted: u64,
    pub streams_given_up: u64,
    /// Granted interval of the fast / slow stream group (µs; 0 = not granted yet).
    pub stream_fast_interval_us: u64,
    pub stream_slow_interval_us: u64,
    /// STATUSTEXTs held back as repeats (counted, summarised once per window).
    pub statustext_suppressed: u64,
}

/// Why a companion could not be built from its configuration.
#[derive(Debug, thiserror::Error)]
pub enum CompanionError {
    #[error(transparent)]
    Build(#[from] BuildError),
}

/// The companion: the composition of its stages.
pub struct Companion {
    mode: OutputMode,
    ingest: Ingest,
    estimator: SurfaceEstimator,
    diagnoser: DiagnoserStage,
    supervisor: SupervisorStage,
    phase: PhaseGate,
    reference: ReferenceStage,
    law: RateLaw,
    output: Output,
    reports: Reports,
    /// The vehicle's channel map (servo outputs are used only once it is known).
    params: ParamsStage,
    /// `companion.airspeed_scheduling`.
    airspeed_scheduling: bool,
    /// `companion.gyro_check_autopilot_attitude`.
    gyro_check_autopilot_attitude: bool,
    /// The latest results of the stages, for the periodic reports.
    latest: Snapshot,
}

impl Companion {
    pub fn new(airframe: Airframe, cfg: &Config, mode: OutputMode) -> Result<Self, CompanionError> {
        Ok(Self {
            mode,
            ingest: Ingest::new(&airframe, &cfg.companion),
            estimator: SurfaceEstimator::new(&airframe, cfg)?,
            diagnoser: DiagnoserStage::new(&airframe, cfg)?,
            supervisor: SupervisorStage::new(&airframe, &cfg.diagnosis),
            phase: PhaseGate::new(&cfg.companion),
            reference: ReferenceStage::new(&cfg.companion, mode),
            law: RateLaw::new(cfg, mode)?,
            output: Output::new(&cfg.companion, mode),
            params: ParamsStage::new(
                &airframe,
                cfg.companion.channel_map,
                cfg.companion.param_timeout_s,
            ),
            reports: Reports::new(airframe, &cfg.companion),
            airspeed_scheduling: cfg.companion.airspeed_scheduling,
            gyro_check_autopilot_attitude: cfg.companion.gyro_check_autopilot_attitude,
            latest: Snapshot::default(),
        })
    }

    pub fn autopilot(&self) -> Option<(u8, u8, AutopilotKind)> {
        self.ingest.autopilot()
    }

    /// The surface → channel map in force (None until known, or after a refusal).
    pub fn channel_map(&self) -> Option<&mavftc_core::channel_map::ChannelMap> {
        self.params.map()
    }

    pub fn supervisor_state(&self) -> SupervisorState {
        self.supervisor.state()
    }

    /// Latest fault estimate f̂ (rad/s²).
    pub fn fault_estimate(&self) -> Vec3 {
        self.latest.est.fault_rad_s2
    }

    /// The diagnosis in force (the last sample's, or held), for traces.
    pub fn diagnosis(&self) -> mavftc_core::diagnose::Diagnosis {
        self.latest.diag
    }

    /// Timestamp of the last admitted gyro sample (µs, autopilot clock).
    pub fn last_sample_us(&self) -> Option<u64> {
        self.ingest.last_sample_us()
    }

    pub fn mode(&self) -> OutputMode {
        self.mode
    }

    /// Whether the flight-phase gate lets the detector judge, and if not why.
    pub fn phase(&self) -> (bool, Option<Closed>) {
        (self.phase.open(), self.phase.reason())
    }

    /// Where the monitor-mode rate reference came from at the last sample.
    pub fn reference_source(&self) -> MonitorSource {
        self.reference.source()
    }

    /// The latest air data of the autopilot (airspeed, density, specific force; pure).
    pub fn air_data(&self) -> AirData {
        self.ingest.air_data()
    }

    /// Our (system, component) ids as they go on the wire.
    pub fn header_ids(&self) -> (u8, u8) {
        self.ingest.header_ids()
    }

    /// The granted rate of message `id` (Hz), once the autopilot granted it.
    pub fn granted_stream_hz(&self, id: u32) -> Option<f64> {
        self.ingest.streams().granted_hz(id)
    }

    /// Everything counted so far, from every stage.
    pub fn counters(&self) -> Counters {
        let r = self.reports.counts();
        Counters {
            setpoints_sent: self.output.setpoints_sent(),
            status_sent: r.status_sent,
            statustext_sent: r.statustext_sent,
            faults_declared: r.faults_declared,
            statustext_suppressed: r.statustext_suppressed,
            ..self.ingest.counters()
        }
    }

    /// The event log (at most `MAX_EVENTS`, the oldest half dropped when full).
    pub fn events(&self) -> &[Event] {
        self.reports.events()
    }

    /// Fault declarations (at most [`MAX_DETECTIONS`]).
    pub fn detections(&self) -> &[Detection] {
        self.reports.detections()
    }

    /// Move the fault declarations and the event log out (for a run summary).
    pub fn take_log(&mut self) -> (Vec<Detection>, Vec<Event>) {
        self.reports.take_log()
    }

    /// Count a value refused by the mapping.
    pub fn on_rejected(&mut self) {
        self.ingest.on_rejected();
    }

    /// Whether setpoints may be sent now (fresh telemetry, output mode active).
    pub fn sending(&self) -> bool {
        self.mode != OutputMode::Monitor && !self.ingest.stale()
    }

    /// Handle one message from system `sys`, component `comp`.
    pub fn on_message(
        &mut self,
        now_s: f64,
        sys: u8,
        comp: u8,
        msg: &Inbound,
        out: &mut Vec<MavMessage>,
    ) {
        self.reports.start(now_s);
        if let Inbound::ParamValue {
            name,
            value,
            param_type,
            ..
        } = msg
        {
            if self.params.asking() == Some((sys, comp)) {
                self.params.on_value(name, *value, *param_type);
            }
        }
        match self.ingest.observe(now_s, sys, comp, msg) {
            Observed::Nothing => {}
            Observed::Notice(severity, text) => self.say(now_s, severity, text, out),
            Observed::Gyro(g) => self.on_gyro(now_s, &g, out),
        }
    }

    /// A change of the link's connection, from the transport: a loss goes to the event log
    /// (nothing can be said on a lost link); a recovery is said by STATUSTEXT, which goes out
    /// on the restored link. Telemetry staleness is still judged by `on_tick`.
    pub fn on_link_event(&mut self, now_s: f64, event: &LinkEvent, out: &mut Vec<MavMessage>) {
        self.reports.start(now_s);
        let sample_t_s = self.ingest.last_sample_us().map(|t| t as f64 * 1e-6);
        match event {
            LinkEvent::Lost { reason } => {
                let text = format!("mavftc: link lost ({reason})");
                self.reports.note(now_s, sample_t_s, text);
            }
            LinkEvent::Restored { down_s, attempts } => {
                let text = format!("mavftc: link back after {down_s:.1} s ({attempts} tries)");
                self.say(now_s, 5, text, out);
            }
        }
    }

    /// Periodic work: heartbeat, stream requests, staleness, reports.
    pub fn on_tick(&mut self, now_s: f64, out: &mut Vec<MavMessage>) {
        self.reports.start(now_s);
        self.reports.heartbeat(now_s, out);
        if let Some(o) = self.ingest.request_streams(now_s, out) {
            self.say(now_s, o.severity, o.text, out);
            if !o.detail.is_empty() {
                self.reports.note(now_s, None, o.detail);
            }
        }
        if let Some(outcome) = self.params.tick(now_s, self.ingest.autopilot(), out) {
            self.on_channel_map(now_s, outcome, out);
        }
        if let Some((severity, text)) = self.ingest.check_stale(now_s, self.mode) {
            let sample_t_s = self.ingest.last_sample_us().map(|t| t as f64 * 1e-6);
            self.reports
                .telemetry(now_s, sample_t_s, reports::Telemetry::Lost, severity, text);
        }
        self.reports.flush_repeats(now_s);
        self.reports.drain_into(out);
        if self.reports.status_due(now_s) && self.ingest.last_sample_us().is_some() {
            self.latest.stale = self.ingest.stale();
            self.latest.state = self.supervisor.state();
            self.reports.status(now_s, self.mode, &self.latest, out);
        }
    }

    /// A STATUSTEXT and an event, stamped with the last admitted sample's time.
    fn say(&mut self, now_s: f64, severity: u8, text: String, out: &mut Vec<MavMessage>) {
        let sample_t_s = self.ingest.last_sample_us().map(|t| t as f64 * 1e-6);
        self.reports.text(now_s, sample_t_s, severity, text);
        self.reports.drain_into(out);
    }

    /// The channel map settled: use it, report it (log, stderr, STATUSTEXT pieces).
    fn on_channel_map(&mut self, now_s: f64, outcome: MapOutcome, out: &mut Vec<MavMessage>) {
        if let MapOutcome::FromAutopilot(m) | MapOutcome::Fallback(m) = &outcome {
            self.ingest.set_servo_calibrations(&m.calibrations());
            tracing::info!("channel map:\n{}", m.report().trim_end());
        }
        let (severity, text) = params::describe(&outcome);
        for piece in params::chunks(&text) {
            self.say(now_s, severity, piece, out);
        }
    }

    fn reset_estimators(&mut self) {
        self.diagnoser.reset();
        self.estimator.reset();
        self.law.reset();
    }

    /// One gyro sample through the stages (see the module doc).
    fn on_gyro(&mut self, now_s: f64, g: &GyroIn, out: &mut Vec<MavMessage>) {
        let arrival = Time {
            now_s,
            sample_us: g.time_us,
            dt_s: 0.0,
        };
        let Some(Admitted {
            t,
            reset,
            recovered,
        }) = self.ingest.step(g, arrival)
        else {
            return;
        };
        if let Some((severity, text)) = self.ingest.take_found() {
            self.say(now_s, severity, text, out);
        }
        if reset {
            self.reset_estimators();
        }
        if recovered {
            let text = "mavftc: telemetry back, estimators restarted".into();
            let sample_t_s = Some(t.sample_s());
            self.reports
                .telemetry(now_s, sample_t_s, reports::Telemetry::Back, 5, text);
            self.reports.drain_into(out);
        }
        let gate = self.phase.step(&self.ingest.phase_in(), t);
        self.on_gate(now_s, gate, out);
        self.latest.y = g.rates_rad_s;
        self.latest.t_us = g.time_us;
        let aligned = self.ingest.aligned(g.time_us);
        if let Some(u_cmd) = aligned.servo.filter(|_| self.params.map().is_some()) {
            self.monitor(g.rates_rad_s, u_cmd, aligned, t, out);
        }
        self.command(g.rates_rad_s, t, out);
    }

    /// The flight condition to schedule the model at: the autopilot's airspeed (VFR_HUD),
    /// density (SCALED_PRESSURE, else the airframe's reference) and the sample's specific force, when `companion.airspeed_scheduling` is on
    /// and an airspeed has been received; else None (the model stays at its reference).
    /// Staleness is the phase gate's concern: while the airspeed is stale the gate is closed
    /// and nothing is judged.
    fn air_condition(&self) -> Option<FlightCondition> {
        if !self.airspeed_scheduling {
            return None;
        }
        let air = self.ingest.air_data();
        // Without a measured density the model keeps the airframe's reference ρ0 (NaN is
        // the schedule's "use the reference"), not ISA sea level: only the airspeed scales.
        let density_kg_m3 = match air.density_source {
            DensitySource::ScaledPressure => air.density_kg_m3,
            DensitySource::IsaSeaLevel => f64::NAN,
        };
        Some(FlightCondition {
            airspeed_m_s: air.airspeed_m_s?,
            density_kg_m3,
            specific_force_m_s2: air.specific_force_m_s2,
        })
    }

    /// Whether the autopilot's attitude may be held against its gyro: the built-in SITL's is
    /// independent of it; an ArduPilot or PX4 EKF integrates the same gyro, so only with
    /// `companion.gyro_check_autopilot_attitude`.
    fn attitude_independent(&self) -> bool {
        match self.ingest.autopilot() {
            Some((_, _, AutopilotKind::MavftcSitl)) => true,
            _ => self.gyro_check_autopilot_attitude,
        }
    }

    /// The flight-phase gate's restart and change (see the module doc).
    fn on_gate(&mut self, now_s: f64, gate: PhaseOut, out: &mut Vec<MavMessage>) {
        if gate.restart {
            self.diagnoser.reset();
            self.estimator.reset();
        }
        match gate.change {
            None => {}
            Some(c @ Change::Armed) => self.say(now_s, 5, c.text(), out),
            Some(c @ Change::Disarmed(reason)) => {
                self.diagnoser.clear();
                self.supervisor.reset();
                self.latest.diag = Default::default();
                self.say(now_s, 5, c.text(), out);
                if reason == Closed::NoAirspeed {
                    let hint = "FTC: min_airspeed_m_s=0 to judge without VFR_HUD";
                    self.say(now_s, 5, hint.into(), out);
                }
            }
        }
    }

    /// Stages 2–5: estimator, diagnoser, supervisor, reports.
    fn monitor(
        &mut self,
        y: Vec3,
        u_cmd: mavftc_sitl::SurfaceVec,
        aligned: ingest::Aligned,
        t: Time,
        out: &mut Vec<MavMessage>,
    ) {
        if let Some(c) = self.air_condition() {
            self.estimator.set_condition(&c);
            self.diagnoser.set_condition(&c);
        }
        let (est, u) = self.estimator.step(&EstimatorIn { y, u_cmd }, t);
        self.latest.est = est;
        let input = DiagnoserIn {
            est,
            y,
            u,
            attitude: aligned.attitude.filter(|_| self.attitude_independent()),
            attitude_stale: aligned.attitude_stale,
            judge: self.phase.open(),
        };
        let diag = self.diagnoser.step(&input, t);
        self.latest.diag = diag;
        if !input.judge {
            return;
        }
        let transition = self.supervisor.step(
            &SupervisorIn {
                diag,
                u_cmd,
                rate_clamp_frac: self.latest.rate_clamp_frac,
            },
            t,
        );
        let input = ReportIn {
            transition,
            diag,
            state: self.supervisor.state(),
        };
        self.reports.step(&input, t);
        self.reports.drain_into(out);
    }

    /// Stages 6–8: reference, control law, output.
    fn command(&mut self, y: Vec3, t: Time, out: &mut Vec<MavMessage>) {
        let input = ReferenceIn {
            y,
            attitude: self.ingest.attitude(),
            autopilot_target: self.ingest.fresh_target(t.sample_us, REFERENCE_MAX_AGE_S),
            pid_desired: self.ingest.pid_desired(REFERENCE_MAX_AGE_S),
            nav_attitude: self.ingest.nav_attitude(REFERENCE_MAX_AGE_S),
        };
        let reference = self.reference.step(&input, t);
        self.latest.reference = reference;
        let input = LawIn {
            reference,
            y,
            diag: self.latest.diag,
            setpoint_in_force: self.output.setpoint_in_force(),
        };
        let law = self.law.step(&input, t);
        self.latest.setpoint = law.setpoint;
        self.latest.rate_clamp_frac = law.rate_clamp_frac;
        self.latest.terms = law.terms;
        let input = OutputIn {
            setpoint: law.setpoint,
            y,
            attitude: self.ingest.attitude(),
            autopilot_target: self.ingest.autopilot_target(),
            engaged_at_us: self.reference.engaged_at_us(),
            autopilot: self.ingest.autopilot(),
            target: self.ingest.target(),
        };
        let sent = self.output.step(&input, t);
        if let Some(m) = sent.mode_request {
            out.push(m);
        }
        if sent.engaged {
            let text = "mavftc: setpoint stream running, asking for OFFBOARD".into();
            self.say(t.now_s, 5, text, out);
        }
        if let Some(m) = sent.setpoint {
            out.push(m);
        }
    }
}

#[cfg(test)]
mod tests;
