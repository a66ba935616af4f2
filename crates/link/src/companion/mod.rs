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
//! # Where the composition lives
//!
//! [`Companion`] (this file) holds the stages and answers the accessors; its steps are split
//! by concern: `routing.rs` routes the messages that are not gyro samples and the link events
//! (and holds the STATUSTEXT helper), `gyro_path.rs` walks one admitted gyro sample through
//! the stages below, `tick.rs` does the periodic work; `counters.rs` holds the summary's
//! [`Counters`].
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
//!    come true the estimator and diagnoser restart, when it closes the diagnosis is cleared;
//!    the supervisor goes back to NOMINAL when the flight is over (disarmed, on the ground:
//!    "FTC Compensating->Nominal: flight over", a transition), and a fault standing when the
//!    gate closes in flight (low airspeed, EKF, stale data, …) is held ("FTC: fault held until
//!    the detector judges again") until the gate opens and judges again; each opening and
//!    closing is said once by STATUSTEXT ("FTC: detector armed" / "FTC: detector disarmed:
//!    <reason>"). While it is
//!    closed the estimator keeps running (it restarts on the way back) and stages 3–5 are held:
//!    no judgement, no declaration; FTC_STATUS then shows `residual_threshold` = +Inf. While
//!    it settles the diagnoser (stage 3) runs as well, its output discarded and stages 4–5
//!    held, so that estimator and diagnoser are converged when the gate opens.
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

use super::mapping::AutopilotKind;
use crate::config::Config;
use mavftc_core::build::BuildError;
use mavftc_core::diagnose::supervisor::SupervisorState;
use mavftc_sitl::{Airframe, Vec3};

pub mod control_law;
mod counters;
pub mod diagnoser;
pub mod estimator;
mod gyro_path;
pub mod ingest;
pub mod output;
pub mod params;
pub mod phase;
pub mod reference;
pub mod reports;
mod routing;
pub mod supervisor;
mod tick;

use control_law::RateLaw;
use diagnoser::DiagnoserStage;
use estimator::SurfaceEstimator;
use ingest::air::AirData;
use ingest::Ingest;
use output::Output;
use params::ParamsStage;
use phase::{Closed, PhaseGate};
use reference::{MonitorSource, ReferenceStage};
use reports::{Reports, Snapshot};
use supervisor::SupervisorStage;

pub use counters::Counters;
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
    /// `companion.yaw_loop_external`.
    yaw_loop_external: bool,
    /// The airframe's model has a specific-force gain (normalised `K` ≠ 0): it needs the
    /// accelerometer beside the gyro (HIGHRES_IMU / SCALED_IMU).
    uses_specific_force: bool,
    /// `companion.steady_specific_force`.
    steady_specific_force: bool,
    /// The airframe's K was identified on the steady-flight specific force
    /// (`specific_force_source = "steady_flight"`): it is fed that, accelerometer or not.
    steady_source: bool,
    /// Samples judged without it (see [`Counters::no_specific_force`]).
    no_specific_force: u64,
    /// The last fallback said (STATUSTEXT once per change of kind).
    fallback_said: Option<Fallback>,
    /// The latest results of the stages, for the periodic reports.
    latest: Snapshot,
}

/// What the model's specific-force term is fed, for want of what (the variants name the missing
/// input and the fallback), when it cannot be fed the source its airframe
/// was identified on (`specific_force_source`): an accelerometer airframe on a link without
/// HIGHRES_IMU / SCALED_IMU gets the steady-flight estimate of the ATTITUDE
/// (`companion.steady_specific_force`) or, without one, level flight; a steady-flight airframe
/// without an ATTITUDE gets level flight. Each is counted (`no_specific_force`) and said.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Fallback {
    /// No accelerometer: the steady-flight estimate of the ATTITUDE.
    AccelSteady,
    /// No accelerometer and no ATTITUDE (or the estimate off): level flight.
    AccelLevel,
    /// A steady-flight airframe without an ATTITUDE: level flight.
    AttitudeLevel,
}

impl Fallback {
    /// The STATUSTEXT (≤ 50 bytes: the wire's length).
    pub(crate) fn text(self) -> &'static str {
        match self {
            Fallback::AccelSteady => "FTC no accel: model at steady-flight force",
            Fallback::AccelLevel => "FTC no accel: model assumes level flight",
            Fallback::AttitudeLevel => "FTC no attitude: model assumes level flight",
        }
    }
}

impl Companion {
    pub fn new(airframe: Airframe, cfg: &Config, mode: OutputMode) -> Result<Self, CompanionError> {
        let uses_specific_force = airframe.normalised.as_ref().is_some_and(|n| {
            n.specific_force_rad_s2_per_m_s2
                .as_flattened()
                .iter()
                .any(|k| *k != 0.0)
        });
        let steady_source = airframe.normalised.as_ref().is_some_and(|n| {
            n.specific_force_source == mavftc_core::airframe::SpecificForceSource::SteadyFlight
        });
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
            yaw_loop_external: cfg.companion.yaw_loop_external,
            uses_specific_force,
            steady_specific_force: cfg.companion.steady_specific_force,
            steady_source,
            no_specific_force: 0,
            fallback_said: None,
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
            no_specific_force: self.no_specific_force,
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
}

#[cfg(test)]
mod tests;
