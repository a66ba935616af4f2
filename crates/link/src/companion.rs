//! The companion's logic, free of I/O and clocks (sans-IO): messages in, messages out.
//!
//! Inputs: decoded MAVLink messages ([`Inbound`]) with the local monotonic time `now_s`
//! at which they arrived (used only for staleness and report pacing), and periodic
//! [`Companion::on_tick`] calls. Estimation runs on the messages' own timestamps
//! (`time_usec` / `time_boot_ms`), never on arrival time.
//!
//! Per gyro sample (HIGHRES_IMU preferred, then SCALED_IMU, then ATTITUDE rates):
//! 1. duplicates (same timestamp) and samples older than the last one are dropped and
//!    counted; a gap longer than `gap_reset_s` resets the observers and integrators;
//! 2. the surface observer (RBF, seed 000, on the airframe model) runs with the surface
//!    deflections from the latest SERVO_OUTPUT_RAW / ACTUATOR_OUTPUT_STATUS, mapped through
//!    the airframe's servo calibration; its estimate feeds the diagnoser and the supervisor;
//! 3. the rate-loop FTC: the autopilot's closed inner loop is modelled per axis as
//!    `ẋ = (x_sp − x)/τ + f_cl` (`ControlModel::rate_loop`); a second RBF observer estimates
//!    `f_cl` from the gyro and the rate setpoint in force, and seed 000's law (eq. 23/25) on
//!    this model gives the corrected setpoint
//!    `x_sp = x + τ (ẋ_r − λ1 e − λ2 ∫e − f̂_cl − u_rc)`, limited to ±`max_rate_rad_s`.
//!    The rate loop uses the gyro corrected by the diagnoser's gyro-bias estimate on an axis
//!    it has declared faulty (`x = y − b̂`); the observers and the diagnoser see the raw gyro
//!    (the bias estimator needs it).
//!    In `monitor` the reference is the autopilot's own ATTITUDE_TARGET rates and nothing is
//!    sent; in `rates`/`attitude` the reference is the configured source (scripted seed-000
//!    profile or attitude hold, started at engagement) and the setpoint is sent at once.
//!
//! Outputs: HEARTBEAT (1 Hz), SET_MESSAGE_INTERVAL requests (retried until ACKed, 3 tries),
//! FTC_STATUS / FTC_ACTUATOR_HEALTH / FTC_SENSOR_HEALTH / FTC_CONTROL and NAMED_VALUE_FLOAT
//! at `status_rate_hz`, STATUSTEXT on every supervisor transition and on telemetry loss /
//! recovery, and SET_ATTITUDE_TARGET in `rates`/`attitude` mode while data is fresh.

use super::dialect::MavMessage;
use super::mapping::{self, ids, AutopilotKind, GyroSource, Inbound};
use crate::config::{CompanionParams, Config, ReferenceSource};
use mavftc_core::allocate::pinv::PseudoInverse;
use mavftc_core::allocate::{Allocator, SurfaceBounds};
use mavftc_core::control::ftc::{FtcController, FtcVariant};
use mavftc_core::control::{ControlTerms, Controller, Reference};
use mavftc_core::diagnose::seed000::Seed000Diagnoser;
use mavftc_core::diagnose::supervisor::{Supervisor, SupervisorState};
use mavftc_core::diagnose::{flags, Diagnoser, Diagnosis, DiagnosisInput, Element};
use mavftc_core::estimate::rbf::RbfObserver;
use mavftc_core::estimate::{Estimate, FaultEstimator, Sample};
use mavftc_core::model::ControlModel;
use mavftc_sitl::kinematics::{quat_from_euler, wrap_pi};
use mavftc_sitl::{Airframe, SurfaceVec, Vec3, MAX_SURFACES};
use nalgebra::UnitQuaternion;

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
    pub wrong_target: u64,
    pub superseded_source: u64,
    pub setpoints_sent: u64,
    pub status_sent: u64,
    pub statustext_sent: u64,
    pub telemetry_losses: u64,
    pub faults_declared: u64,
    pub interval_acks_accepted: u64,
    pub interval_acks_refused: u64,
}

#[derive(Debug, Clone, Copy)]
struct StreamRequest {
    id: u32,
    tries: u32,
    last_try_s: f64,
    acked: Option<bool>,
}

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

/// The companion state.
pub struct Companion {
    p: CompanionParams,
    mode: OutputMode,
    airframe: Airframe,
    surface_obs: RbfObserver,
    diagnoser: Seed000Diagnoser,
    supervisor: Supervisor,
    loop_obs: RbfObserver,
    loop_ctrl: FtcController,
    loop_model: ControlModel,
    pub counters: Counters,
    pub events: Vec<Event>,
    /// The airframe's actuator model, fed with the commanded deflections, so the observer
    /// sees the lagged, rate-limited surface positions rather than the commands.
    actuators: mavftc_sitl::actuator::ActuatorBank,
    autopilot: Option<(u8, u8, AutopilotKind)>,
    own_ids: (u8, u8),
    streams: Vec<StreamRequest>,
    best_source: Option<(GyroSource, f64)>,
    last_gyro_us: Option<u64>,
    last_gyro_rx_s: Option<f64>,
    stale: bool,
    servo: Option<(u64, SurfaceVec)>,
    attitude: Option<(u64, Vec3)>,
    autopilot_target: Option<(u64, Vec3)>,
    setpoint_in_force: Vec3,
    engaged_at_us: Option<u64>,
    hold_attitude: Option<UnitQuaternion<f64>>,
    last_status_s: f64,
    last_heartbeat_s: f64,
    est: Estimate,
    diag: Diagnosis,
    terms: ControlTerms,
    reference: Reference,
    setpoint: Vec3,
    /// Fraction of the last rate setpoint removed by the ±max_rate clamp (0..1).
    rate_clamp_frac: f64,
    y: Vec3,
    t_us: u64,
    boot_s: f64,
    prev_detected: bool,
    /// Units declared since the last NOMINAL: `flags::ACTUATOR` for the moment side (surface
    /// or unisolated moment), `flags::GYRO` for the gyro.
    declared_units: u32,
    /// Fault declarations (at most [`MAX_DETECTIONS`]).
    pub detections: Vec<Detection>,
    prev_element: Option<Element>,
    engage_sent: bool,
    /// Diagnosis starts at this sample time (µs) after a start or reset.
    warm_until_us: Option<u64>,
}

impl Companion {
    pub fn new(airframe: Airframe, cfg: &Config, mode: OutputMode) -> anyhow::Result<Self> {
        let model = ControlModel::from_airframe(&airframe);
        let loop_model = ControlModel::rate_loop(cfg.companion.rate_loop_tau_s);
        let limits: Vec<f64> = airframe.surfaces.iter().map(|s| s.limit_rad).collect();
        let actuators = mavftc_sitl::actuator::ActuatorBank::new(
            &airframe,
            mavftc_sitl::actuator::ActuatorModel::Real,
        );
        let diagnoser = Seed000Diagnoser::new(model, &limits, &cfg.diagnosis, &cfg.observer)?;
        Ok(Self {
            p: cfg.companion,
            mode,
            surface_obs: RbfObserver::new(model, &cfg.observer),
            diagnoser,
            supervisor: Supervisor::new(&cfg.diagnosis),
            loop_obs: RbfObserver::new(
                loop_model,
                &crate::config::RbfParams {
                    gamma: cfg.companion.loop_gamma,
                    ..cfg.observer
                },
            ),
            loop_ctrl: FtcController::new(loop_model, cfg.ftc, FtcVariant::Robust),
            loop_model,
            airframe,
            counters: Counters::default(),
            events: Vec::new(),
            actuators,
            autopilot: None,
            own_ids: (cfg.companion.system_id, cfg.companion.component_id),
            streams: [
                ids::HIGHRES_IMU,
                ids::ATTITUDE,
                ids::SERVO_OUTPUT_RAW,
                ids::ATTITUDE_TARGET,
            ]
            .iter()
            .map(|&id| StreamRequest {
                id,
                tries: 0,
                last_try_s: f64::NEG_INFINITY,
                acked: None,
            })
            .collect(),
            best_source: None,
            last_gyro_us: None,
            last_gyro_rx_s: None,
            stale: true,
            servo: None,
            attitude: None,
            autopilot_target: None,
            setpoint_in_force: Vec3::zeros(),
            engaged_at_us: None,
            hold_attitude: None,
            last_status_s: f64::NEG_INFINITY,
            last_heartbeat_s: f64::NEG_INFINITY,
            est: Estimate::default(),
            diag: Diagnosis::default(),
            terms: ControlTerms::default(),
            reference: Reference::default(),
            setpoint: Vec3::zeros(),
            rate_clamp_frac: 0.0,
            y: Vec3::zeros(),
            t_us: 0,
            boot_s: f64::NAN,
            prev_detected: false,
            declared_units: 0,
            detections: Vec::new(),
            prev_element: None,
            engage_sent: false,
            warm_until_us: None,
        })
    }

    pub fn autopilot(&self) -> Option<(u8, u8, AutopilotKind)> {
        self.autopilot
    }

    pub fn supervisor_state(&self) -> SupervisorState {
        self.supervisor.state()
    }

    /// Latest fault estimate f̂ (rad/s²).
    pub fn fault_estimate(&self) -> Vec3 {
        self.est.fault_rad_s2
    }

    pub fn mode(&self) -> OutputMode {
        self.mode
    }

    /// Our (system, component) ids as they go on the wire.
    pub fn header_ids(&self) -> (u8, u8) {
        let sys = if self.own_ids.0 == 0 {
            self.autopilot.map(|a| a.0).unwrap_or(1)
        } else {
            self.own_ids.0
        };
        (sys, self.own_ids.1)
    }

    fn target(&self) -> (u8, u8) {
        self.autopilot.map(|(s, c, _)| (s, c)).unwrap_or((1, 1))
    }

    fn boot_ms(&self, now_s: f64) -> u32 {
        if self.boot_s.is_nan() {
            0
        } else {
            ((now_s - self.boot_s) * 1e3) as u32
        }
    }

    fn text(&mut self, now_s: f64, severity: u8, msg: String, out: &mut Vec<MavMessage>) {
        tracing::info!(severity, "{msg}");
        self.push_event(Event {
            t_s: now_s,
            sample_t_s: self.last_gyro_us.map(|t| t as f64 * 1e-6),
            text: msg.clone(),
            state: None,
            element: None,
        });
        out.push(mapping::status_text(severity, &msg));
        self.counters.statustext_sent += 1;
    }

    /// Keep at most `MAX_EVENTS` events (the oldest half goes when full), so a long run
    /// does not grow without bound.
    fn push_event(&mut self, e: Event) {
        const MAX_EVENTS: usize = 10_000;
        if self.events.len() >= MAX_EVENTS {
            self.events.drain(..MAX_EVENTS / 2);
        }
        self.events.push(e);
    }

    /// Count a value refused by the mapping.
    pub fn on_rejected(&mut self) {
        self.counters.rejected_values += 1;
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
        if self.boot_s.is_nan() {
            self.boot_s = now_s;
        }
        match msg {
            Inbound::Heartbeat {
                autopilot,
                is_vehicle,
                ..
            } => {
                if *is_vehicle && self.autopilot.is_none() {
                    self.autopilot = Some((sys, comp, *autopilot));
                    let name = match autopilot {
                        AutopilotKind::Px4 => "PX4",
                        AutopilotKind::ArduPilot => "ArduPilot",
                        AutopilotKind::MavftcSitl => "mavftc SITL",
                        AutopilotKind::Other => "generic autopilot",
                    };
                    self.text(
                        now_s,
                        6,
                        format!("mavftc: found {name} (sys {sys} comp {comp})"),
                        out,
                    );
                }
            }
            _ if self.autopilot.map(|a| a.0 != sys).unwrap_or(false) => {
                // Only the autopilot's own telemetry drives the estimators.
                if matches!(
                    msg,
                    Inbound::Gyro { .. }
                        | Inbound::Servo { .. }
                        | Inbound::Attitude { .. }
                        | Inbound::AttitudeTarget { .. }
                ) {
                    self.counters.wrong_target += 1;
                }
            }
            Inbound::CommandAck {
                command,
                result,
                target_system,
                target_component,
            } if *command == ids::CMD_SET_MESSAGE_INTERVAL
                && (*target_system == 0 || *target_system == self.header_ids().0)
                && (*target_component == 0 || *target_component == self.own_ids.1) =>
            {
                // ACKs do not name the message id; assign to the oldest unacked request.
                if let Some(s) = self
                    .streams
                    .iter_mut()
                    .find(|s| s.acked.is_none() && s.tries > 0)
                {
                    let ok = *result == ids::RESULT_ACCEPTED;
                    s.acked = Some(ok);
                    if ok {
                        self.counters.interval_acks_accepted += 1;
                    } else {
                        self.counters.interval_acks_refused += 1;
                    }
                }
            }
            Inbound::Servo { time_us, pwm_us } => {
                let mut u = SurfaceVec::zeros();
                for (j, s) in self.airframe.surfaces.iter().enumerate() {
                    let ch = s.servo.channel as usize;
                    match pwm_us.get(ch - 1).copied() {
                        Some(p) if p != 0 => match s.servo.us_to_rad(p as f64) {
                            Some(r) => u[j] = r,
                            None => {
                                self.counters.rejected_values += 1;
                                return;
                            }
                        },
                        _ => {}
                    }
                }
                self.servo = Some((*time_us, u));
            }
            Inbound::Attitude { time_us, euler_rad } => {
                self.attitude = Some((*time_us, *euler_rad))
            }
            Inbound::AttitudeTarget {
                time_us,
                rates_rad_s,
            } => self.autopilot_target = Some((*time_us, *rates_rad_s)),
            Inbound::Gyro {
                time_us,
                rates_rad_s,
                source,
            } => self.on_gyro(now_s, *time_us, *rates_rad_s, *source, out),
            _ => {}
        }
    }

    fn reset_estimators(&mut self) {
        self.warm_until_us = None;
        self.surface_obs.reset();
        self.loop_obs.reset();
        self.loop_ctrl.reset();
        self.diagnoser.reset();
    }

    fn on_gyro(
        &mut self,
        now_s: f64,
        time_us: u64,
        y: Vec3,
        source: GyroSource,
        out: &mut Vec<MavMessage>,
    ) {
        if self.autopilot.is_none() {
            // Wait for the autopilot's heartbeat before trusting any telemetry.
            self.counters.before_heartbeat += 1;
            return;
        }
        // Prefer the best source seen within the last second.
        match self.best_source {
            Some((best, seen)) if source > best && now_s - seen < 1.0 => {
                self.counters.superseded_source += 1;
                return;
            }
            Some((best, _)) if source <= best => self.best_source = Some((source, now_s)),
            _ => self.best_source = Some((source, now_s)),
        }
        let mut dt = 0.0;
        if let Some(last) = self.last_gyro_us {
            if time_us == last {
                self.counters.duplicates += 1;
                return;
            }
            if time_us < last {
                if last - time_us > 10_000_000 {
                    // Autopilot rebooted (its clock restarted): start again.
                    self.reset_estimators();
                    self.counters.gap_resets += 1;
                } else {
                    self.counters.out_of_order += 1;
                    return;
                }
            } else {
                dt = (time_us - last) as f64 * 1e-6;
                if dt > self.p.gap_reset_s {
                    self.counters.gap_resets += 1;
                    self.reset_estimators();
                    dt = 0.0;
                }
            }
        }
        self.last_gyro_us = Some(time_us);
        self.last_gyro_rx_s = Some(now_s);
        self.counters.gyro_samples += 1;
        if self.stale {
            self.stale = false;
            if self.counters.telemetry_losses > 0 {
                self.text(
                    now_s,
                    5,
                    "mavftc: telemetry back, estimators restarted".into(),
                    out,
                );
            }
        }
        self.y = y;
        self.t_us = time_us;
        // 2. Surface observer + diagnosis (needs surface positions).
        if let Some((_, u_cmd)) = self.servo {
            let u = if dt > 0.0 {
                self.actuators.step(&u_cmd, dt)
            } else {
                self.actuators.set_positions(&u_cmd);
                u_cmd
            };
            let est = self.surface_obs.step(
                &Sample {
                    t_s: time_us as f64 * 1e-6,
                    gyro_rad_s: y,
                    surfaces_rad: u,
                },
                dt,
            );
            self.est = est;
            let warm = *self
                .warm_until_us
                .get_or_insert(time_us + (self.p.warmup_s * 1e6) as u64);
            let input = DiagnosisInput {
                t_s: time_us as f64 * 1e-6,
                estimate: &est,
                gyro_rad_s: y,
                surfaces_rad: u,
                attitude_rad: self.attitude.map(|a| a.1),
            };
            if time_us >= warm {
                self.diag = self.diagnoser.step(&input, dt);
            }
            let shortfall = self.authority_shortfall(&u_cmd);
            if let Some(tr) = self
                .supervisor
                .step(time_us as f64 * 1e-6, &self.diag, shortfall, dt)
            {
                let sev = tr.to.severity();
                let what = describe(
                    &self.airframe,
                    tr.element,
                    tr.class.map(|c| format!("{c:?}")),
                );
                self.text(
                    now_s,
                    sev,
                    format!("FTC {:?}->{:?}: {what}", tr.from, tr.to),
                    out,
                );
                if let Some(e) = self.events.last_mut() {
                    e.state = Some(tr.to);
                    e.element = tr.element;
                }
            }
            if self.diag.element != self.prev_element {
                // Every change of the blamed element is an event (STATUSTEXT is only sent on
                // supervisor transitions); the demo reports the settled one.
                self.prev_element = self.diag.element;
                self.push_event(Event {
                    t_s: now_s,
                    sample_t_s: Some(time_us as f64 * 1e-6),
                    text: format!(
                        "blamed: {}",
                        describe(
                            &self.airframe,
                            self.diag.element,
                            self.diag.class.map(|c| format!("{c:?}"))
                        )
                    ),
                    state: None,
                    element: self.diag.element,
                });
            }
            self.declare(now_s, time_us, out);
        }
        // 3. Rate-loop FTC.
        let engaged = self.mode != OutputMode::Monitor;
        if engaged && self.engaged_at_us.is_none() {
            self.engaged_at_us = Some(time_us);
            self.hold_attitude = self.attitude.map(|a| quat_from_euler(&a.1));
        }
        self.reference = self.reference_at(time_us);
        // Rates for the loop: the gyro less the bias of an axis declared faulty.
        let x = if self.diag.flags & flags::GYRO != 0 {
            y - self.diag.gyro_bias_rad_s
        } else {
            y
        };
        let sample = Sample {
            t_s: time_us as f64 * 1e-6,
            gyro_rad_s: x,
            surfaces_rad: vec3_to_surfaces(&self.setpoint_in_force),
        };
        let est_cl = self.loop_obs.step(&sample, dt);
        let terms = self
            .loop_ctrl
            .step(&self.reference, &x, &est_cl, dt, &Vec3::zeros());
        let a = PseudoInverse.allocate(
            &terms.virtual_rad_s2,
            self.loop_model.b(),
            &SurfaceBounds::unbounded(),
        );
        let lim = self.p.max_rate_rad_s;
        let raw = Vec3::new(a.u_rad[0], a.u_rad[1], a.u_rad[2]);
        self.setpoint = raw.map(|r| r.clamp(-lim, lim));
        let n = raw.norm();
        self.rate_clamp_frac = if engaged && n > 1e-9 && n.is_finite() {
            ((raw - self.setpoint).norm() / n).min(1.0)
        } else {
            0.0
        };
        self.terms = terms;
        match self.mode {
            OutputMode::Monitor => {
                self.setpoint_in_force = self.autopilot_target.map(|t| t.1).unwrap_or(y);
            }
            OutputMode::Rates => {
                // A mode request goes out before the setpoint it accompanies, so that a
                // lockstep SITL sees both at the same step.
                self.maybe_engage(now_s, time_us, out);
                out.push(mapping::set_rates(
                    sample_ms(time_us),
                    self.target(),
                    &self.setpoint,
                ));
                self.counters.setpoints_sent += 1;
                self.setpoint_in_force = self.setpoint;
            }
            OutputMode::Attitude => {
                if let Some((_, e)) = self.attitude {
                    let q = quat_from_euler(&e)
                        * UnitQuaternion::from_scaled_axis(self.setpoint * self.p.attitude_lead_s);
                    let qq = q.into_inner();
                    self.maybe_engage(now_s, time_us, out);
                    out.push(mapping::set_attitude(
                        sample_ms(time_us),
                        self.target(),
                        [qq.w as f32, qq.i as f32, qq.j as f32, qq.k as f32],
                    ));
                    self.counters.setpoints_sent += 1;
                    self.setpoint_in_force = self.setpoint;
                }
            }
        }
    }

    /// Count a declaration: the first detection after NOMINAL, or while a fault is being
    /// handled, a fault of a unit (gyro / surfaces) not declared yet, which is also announced
    /// by STATUSTEXT (the supervisor makes no transition for it).
    fn declare(&mut self, now_s: f64, time_us: u64, out: &mut Vec<MavMessage>) {
        // Two units: the moment side (a surface, or a moment not isolated to one) and the gyro.
        // A verdict moving between ACTUATOR and ADDITIVE is isolation settling, not a new fault.
        const MOMENT: u32 = flags::ACTUATOR;
        if self.supervisor_state() == SupervisorState::Nominal && !self.diag.detected {
            self.declared_units = 0;
        }
        let mut units = self.diag.flags & flags::GYRO;
        if self.diag.flags & (flags::ACTUATOR | flags::ADDITIVE) != 0 {
            units |= MOMENT;
        }
        let fresh = self.diag.detected && !self.prev_detected;
        let another = self.diag.detected && self.prev_detected && units & !self.declared_units != 0;
        self.prev_detected = self.diag.detected;
        if !(fresh || another) {
            if self.diag.detected {
                self.declared_units |= units;
            }
            return;
        }
        self.declared_units |= units;
        self.counters.faults_declared += 1;
        let blamed = describe(
            &self.airframe,
            self.diag.element,
            self.diag.class.map(|c| format!("{c:?}")),
        );
        if another {
            self.text(
                now_s,
                2,
                format!("FTC new fault while handling another: {blamed}"),
                out,
            );
        }
        if self.detections.len() < MAX_DETECTIONS {
            self.detections.push(Detection {
                sample_t_s: time_us as f64 * 1e-6,
                blamed,
                flags: self.diag.flags,
            });
        }
    }

    /// Authority shortfall for the supervisor (0 = none, 1 = none of the demand attained),
    /// from what is observable beside an autopilot while a fault is declared:
    /// - in `rates`/`attitude` mode, the fraction of the FTC rate setpoint removed by the
    ///   ±`max_rate_rad_s` clamp (the law asks for more than it may command);
    /// - 1 while any surface not blamed for the fault is commanded within 2 % of its limit:
    ///   the autopilot's healthy surfaces are pinned, so no moment is left to counter the
    ///   fault (the supervisor's `degraded_hold_s` makes this "pinned persistently").
    ///
    /// The shortfall of the allocation itself cannot be seen from here: the autopilot
    /// allocates, and only its (already saturated) outputs are on the wire.
    fn authority_shortfall(&self, u_cmd: &SurfaceVec) -> f64 {
        if !self.diag.detected {
            return 0.0;
        }
        let blamed = match self.diag.element {
            Some(Element::Surface(i)) => Some(i),
            _ => None,
        };
        let pinned = self.airframe.surfaces.iter().enumerate().any(|(i, s)| {
            Some(i) != blamed && s.limit_rad > 0.0 && u_cmd[i].abs() >= 0.98 * s.limit_rad
        });
        if pinned {
            1.0
        } else {
            self.rate_clamp_frac
        }
    }

    fn maybe_engage(&mut self, now_s: f64, time_us: u64, out: &mut Vec<MavMessage>) {
        if !self.p.engage || self.engage_sent {
            return;
        }
        let Some(t0) = self.engaged_at_us else { return };
        if time_us.saturating_sub(t0) < 500_000 {
            return;
        }
        let Some((_, _, kind)) = self.autopilot else {
            return;
        };
        let custom = match kind {
            AutopilotKind::MavftcSitl => 1.0,
            AutopilotKind::Px4 => 6.0,
            _ => return,
        };
        self.engage_sent = true;
        if let Some(m) = mapping::command_long(
            self.target(),
            ids::CMD_DO_SET_MODE,
            [1.0, custom, 0.0, 0.0, 0.0, 0.0, 0.0],
        ) {
            out.push(m);
        }
        self.text(
            now_s,
            5,
            "mavftc: setpoint stream running, asking for OFFBOARD".into(),
            out,
        );
    }

    fn reference_at(&self, time_us: u64) -> Reference {
        if self.mode == OutputMode::Monitor {
            return Reference {
                rates_rad_s: self.autopilot_target.map(|t| t.1).unwrap_or(self.y),
                rates_dot_rad_s2: Vec3::zeros(),
            };
        }
        match self.p.reference {
            ReferenceSource::Script => {
                let t0 = if self.p.reference_from_boot {
                    0
                } else {
                    self.engaged_at_us.unwrap_or(time_us)
                };
                let t = (time_us.saturating_sub(t0)) as f64 * 1e-6;
                let r = mavftc_core::reference::cao2019::reference(t);
                // The §5 profile starts at ψ = 1 rad with nonzero rates; scale it down.
                let k = self.p.reference_scale;
                Reference {
                    rates_rad_s: r.rates_rad_s * k,
                    rates_dot_rad_s2: r.rates_dot_rad_s2 * k,
                }
            }
            ReferenceSource::Hold => {
                let (Some(hold), Some((_, e))) = (self.hold_attitude, self.attitude) else {
                    return Reference::default();
                };
                let err = quat_from_euler(&e).inverse() * hold;
                let v = err.scaled_axis();
                let v = Vec3::new(wrap_pi(v[0]), wrap_pi(v[1]), wrap_pi(v[2]));
                Reference {
                    rates_rad_s: v * self.p.hold_gain_1_s,
                    rates_dot_rad_s2: Vec3::zeros(),
                }
            }
        }
    }

    /// Periodic work: heartbeat, stream requests, staleness, reports.
    pub fn on_tick(&mut self, now_s: f64, out: &mut Vec<MavMessage>) {
        if self.boot_s.is_nan() {
            self.boot_s = now_s;
        }
        if now_s - self.last_heartbeat_s >= 1.0 {
            self.last_heartbeat_s = now_s;
            out.push(mapping::companion_heartbeat());
        }
        if self.autopilot.is_some() {
            let target = self.target();
            let rate = self.p.stream_rate_hz;
            for s in self.streams.iter_mut() {
                if s.acked.is_none() && s.tries < 3 && now_s - s.last_try_s >= 1.0 {
                    s.tries += 1;
                    s.last_try_s = now_s;
                    if let Some(m) = mapping::set_message_interval(target, s.id, rate) {
                        out.push(m);
                    }
                }
            }
        }
        if let Some(rx) = self.last_gyro_rx_s {
            if !self.stale && now_s - rx > self.p.stale_timeout_s {
                self.stale = true;
                self.counters.telemetry_losses += 1;
                let what = if self.mode == OutputMode::Monitor {
                    "monitoring paused"
                } else {
                    "setpoints stopped"
                };
                self.text(
                    now_s,
                    3,
                    format!(
                        "mavftc: telemetry lost > {:.0} ms, {what}",
                        self.p.stale_timeout_s * 1e3
                    ),
                    out,
                );
            }
        }
        if now_s - self.last_status_s >= 1.0 / self.p.status_rate_hz && self.last_gyro_us.is_some()
        {
            self.last_status_s = now_s;
            self.push_status(now_s, out);
        }
    }

    /// Whether setpoints may be sent now (fresh telemetry, output mode active).
    pub fn sending(&self) -> bool {
        self.mode != OutputMode::Monitor && !self.stale
    }

    fn push_status(&mut self, now_s: f64, out: &mut Vec<MavMessage>) {
        let d = &self.diag;
        let mut fl = d.flags;
        if self.stale {
            fl |= flags::TELEMETRY_LOSS;
        }
        let output_mode = match (self.mode, self.stale) {
            (OutputMode::Monitor, _) => 0,
            (_, true) => 3,
            (OutputMode::Rates, false) => 1,
            (OutputMode::Attitude, false) => 2,
        };
        let blamed = match d.element {
            Some(Element::Surface(i)) => i as i8,
            Some(Element::Gyro(a)) => 8 + a as i8,
            _ => -1,
        };
        out.push(mapping::ftc_status(&mapping::FtcStatus {
            time_us: self.t_us,
            fault_estimate_rad_s2: self.est.fault_rad_s2,
            residual_rad_s: self.est.residual_rad_s,
            residual_norm: d.residual_norm,
            residual_threshold: d.threshold,
            fault_flags: fl,
            state: self.supervisor.state() as u8,
            output_mode,
            blamed_element: blamed,
        }));
        let n = self.airframe.n_surfaces();
        let mut eff = [f64::NAN; 8];
        let mut stuck = [f64::NAN; 8];
        let mut hf = [0u8; 8];
        for j in 0..n.min(MAX_SURFACES) {
            eff[j] = d.effectiveness[j];
            stuck[j] = d.stuck_rad[j];
            if d.element == Some(Element::Surface(j)) {
                hf[j] |= 32 | 1;
                hf[j] |= match d.class {
                    Some(mavftc_core::diagnose::FaultClass::Stuck) => 2,
                    Some(mavftc_core::diagnose::FaultClass::HardOver) => 4,
                    Some(mavftc_core::diagnose::FaultClass::Float) => 8,
                    Some(mavftc_core::diagnose::FaultClass::LossOfEffectiveness) => 16,
                    _ => 0,
                };
            }
        }
        out.push(mapping::actuator_health(&mapping::ActuatorHealth {
            time_us: self.t_us,
            effectiveness: eff,
            stuck_rad: stuck,
            health_flags: hf,
            surface_count: n as u8,
        }));
        let mut sf = 0u16;
        for a in 0..3 {
            if d.element == Some(Element::Gyro(a)) {
                sf |= 1 << a;
            }
        }
        if self.stale {
            sf |= 32;
        }
        out.push(mapping::sensor_health(&mapping::SensorHealth {
            time_us: self.t_us,
            gyro_bias_rad_s: d.gyro_bias_rad_s,
            corrected_rates_rad_s: self.y - d.gyro_bias_rad_s,
            flags: sf,
        }));
        out.push(mapping::ftc_control(&mapping::FtcControl {
            time_us: self.t_us,
            reference_rates_rad_s: self.reference.rates_rad_s,
            setpoint_rates_rad_s: self.setpoint,
            fault_compensation_rad_s2: self.terms.compensation_rad_s2,
            robust_term_rad_s2: self.terms.robust_rad_s2,
        }));
        let ms = self.boot_ms(now_s);
        out.push(mapping::named_value(
            ms,
            "FTC_STATE",
            self.supervisor.state() as u8 as f64,
        ));
        out.push(mapping::named_value(ms, "FTC_RES", d.residual_norm));
        out.push(mapping::named_value(ms, "FTC_THR", d.threshold));
        out.push(mapping::named_value(ms, "FTC_FP", self.est.fault_rad_s2[0]));
        out.push(mapping::named_value(ms, "FTC_FQ", self.est.fault_rad_s2[1]));
        out.push(mapping::named_value(ms, "FTC_FR", self.est.fault_rad_s2[2]));
        self.counters.status_sent += 1;
    }
}

fn vec3_to_surfaces(v: &Vec3) -> SurfaceVec {
    let mut u = SurfaceVec::zeros();
    u[0] = v[0];
    u[1] = v[1];
    u[2] = v[2];
    u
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

/// `time_boot_ms` of a setpoint: the autopilot's time (ms) of the gyro sample it was computed
/// from, so that a receiver can tell which sample a setpoint answers (our lockstep SITL waits
/// on it; PX4 and ArduPilot ignore the field of SET_ATTITUDE_TARGET).
fn sample_ms(time_us: u64) -> u32 {
    (time_us / 1000) as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    fn comp(mode: OutputMode) -> Companion {
        Companion::new(Airframe::cao2019(), &Config::default(), mode).unwrap()
    }

    fn hb(c: &mut Companion, out: &mut Vec<MavMessage>) {
        c.on_message(
            0.0,
            1,
            1,
            &Inbound::Heartbeat {
                autopilot: AutopilotKind::MavftcSitl,
                is_vehicle: true,
                custom_mode: SITL_MARKER,
            },
            out,
        );
    }

    const SITL_MARKER: u32 = mapping::SITL_MODE_MARKER;

    fn gyro(c: &mut Companion, now: f64, t_us: u64, out: &mut Vec<MavMessage>) {
        c.on_message(
            now,
            1,
            1,
            &Inbound::Gyro {
                time_us: t_us,
                rates_rad_s: Vec3::new(0.01, 0.0, 0.0),
                source: GyroSource::HighresImu,
            },
            out,
        );
    }

    #[test]
    fn waits_for_heartbeat_then_counts_duplicates_reordering_and_gaps() {
        let mut c = comp(OutputMode::Monitor);
        let mut out = Vec::new();
        gyro(&mut c, 0.0, 1000, &mut out);
        assert_eq!(c.counters.before_heartbeat, 1);
        hb(&mut c, &mut out);
        c.on_message(
            0.0,
            1,
            1,
            &Inbound::Servo {
                time_us: 0,
                pwm_us: [1500; 16],
            },
            &mut out,
        );
        gyro(&mut c, 0.01, 10_000, &mut out);
        gyro(&mut c, 0.02, 14_000, &mut out);
        gyro(&mut c, 0.02, 14_000, &mut out); // duplicate
        gyro(&mut c, 0.03, 12_000, &mut out); // older
        gyro(&mut c, 0.04, 18_000, &mut out);
        gyro(&mut c, 0.5, 418_000, &mut out); // 400 ms gap > 100 ms
        assert_eq!(c.counters.gyro_samples, 4);
        assert_eq!(c.counters.duplicates, 1);
        assert_eq!(c.counters.out_of_order, 1);
        assert_eq!(c.counters.gap_resets, 1);
    }

    #[test]
    fn only_the_autopilots_telemetry_is_used() {
        let mut c = comp(OutputMode::Monitor);
        let mut out = Vec::new();
        hb(&mut c, &mut out);
        c.on_message(
            0.0,
            7,
            1,
            &Inbound::Gyro {
                time_us: 5,
                rates_rad_s: Vec3::zeros(),
                source: GyroSource::HighresImu,
            },
            &mut out,
        );
        assert_eq!(c.counters.wrong_target, 1);
        assert_eq!(c.counters.gyro_samples, 0);
    }

    #[test]
    fn monitor_never_commands_and_rates_stops_on_stale_data() {
        let mut out = Vec::new();
        let mut m = comp(OutputMode::Monitor);
        hb(&mut m, &mut out);
        for k in 0..100u64 {
            gyro(&mut m, k as f64 * 0.004, 1000 + k * 4000, &mut out);
            m.on_tick(k as f64 * 0.004, &mut out);
        }
        assert!(!out.iter().any(|x| matches!(x, MavMessage::SET_ATTITUDE_TARGET(_) | MavMessage::COMMAND_LONG(_) if !matches!(x, MavMessage::COMMAND_LONG(c) if c.command as u32 == ids::CMD_SET_MESSAGE_INTERVAL))));
        assert_eq!(m.counters.setpoints_sent, 0);

        let mut r = comp(OutputMode::Rates);
        out.clear();
        hb(&mut r, &mut out);
        for k in 0..50u64 {
            gyro(&mut r, k as f64 * 0.004, 1000 + k * 4000, &mut out);
        }
        assert_eq!(r.counters.setpoints_sent, 50);
        // No data for 300 ms: stale → STATUSTEXT, no more setpoints until fresh data.
        out.clear();
        r.on_tick(0.2 + 0.3, &mut out);
        assert!(!r.sending());
        assert!(out.iter().any(|x| matches!(x, MavMessage::STATUSTEXT(_))));
        assert_eq!(r.counters.telemetry_losses, 1);
        gyro(&mut r, 0.6, 1000 + 50 * 4000 + 500_000, &mut out);
        assert!(r.sending());
    }
}
