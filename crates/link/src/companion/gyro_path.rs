//! The gyro side of the composition: one admitted gyro sample through ingest, the
//! flight-phase gate, the monitor stages (estimator, diagnoser, supervisor, reports) and the
//! command stages (reference, control law, output), as the module doc of
//! [`super`] walks it.
//!
//! Input: a gyro sample ([`GyroIn`]: rad/s, body FRD, µs autopilot timestamp) with its local
//! arrival time `now_s` (s). Output: messages appended to `out` in the order the stages
//! produce them (STATUSTEXTs of ingest and the gate, reports, then the setpoint).

use super::control_law::LawIn;
use super::diagnoser::DiagnoserIn;
use super::estimator::EstimatorIn;
use super::ingest::air::DensitySource;
use super::ingest::{self, Admitted, GyroIn};
use super::output::OutputIn;
use super::phase::{Change, Closed, PhaseIn, PhaseOut};
use super::reference::{ReferenceIn, REFERENCE_MAX_AGE_S};
use super::reports::{self, ReportIn};
use super::supervisor::SupervisorIn;
use super::{Companion, Fallback, Stage, Time};
use crate::dialect::MavMessage;
use crate::mapping::AutopilotKind;
use mavftc_core::diagnose::supervisor::SupervisorState;
use mavftc_core::model::FlightCondition;
use mavftc_sitl::Vec3;

impl Companion {
    fn reset_estimators(&mut self) {
        self.diagnoser.reset();
        self.estimator.reset();
        self.law.reset();
    }

    /// One gyro sample through the stages (see the module doc).
    pub(super) fn on_gyro(&mut self, now_s: f64, g: &GyroIn, out: &mut Vec<MavMessage>) {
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
        let gate = self.phase.step(&self.phase_in(), t);
        self.on_gate(now_s, gate, out);
        if let Some((_, _, kind)) = self.ingest.autopilot() {
            if self
                .diagnoser
                .decide_floor(kind == AutopilotKind::MavftcSitl)
            {
                let text = "FTC: adaptive detection floor (external autopilot)".into();
                self.say(now_s, 6, text, out);
            }
        }
        self.latest.y = g.rates_rad_s;
        self.latest.t_us = g.time_us;
        let aligned = self.ingest.aligned(g.time_us);
        if let Some(u_cmd) = aligned.servo.filter(|_| self.params.map().is_some()) {
            self.monitor(g.rates_rad_s, u_cmd, aligned, t, out);
        }
        self.command(g.rates_rad_s, t, out);
    }

    /// The gate's input. The built-in SITL's HEARTBEAT `custom_mode` carries its control
    /// source, not a flight mode: its mode changes are not flight-phase changes.
    fn phase_in(&self) -> PhaseIn {
        let mut i = self.ingest.phase_in();
        if matches!(
            self.ingest.autopilot(),
            Some((_, _, AutopilotKind::MavftcSitl))
        ) {
            i.mode = None;
        }
        i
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

    /// The flight condition to schedule the model at: the autopilot's airspeed (VFR_HUD),
    /// density (SCALED_PRESSURE, else the airframe's reference) and what the model's
    /// specific-force term is fed, when `companion.airspeed_scheduling` is on and an airspeed
    /// has been received; else None (the model stays at its reference, level flight).
    /// Staleness is the phase gate's concern: while the airspeed is stale the gate is closed
    /// and nothing is judged. With the condition, the fallback in force, if the model is not
    /// fed the source its airframe was identified on (module doc of [`Fallback`]).
    fn air_condition(&self, attitude: Option<Vec3>) -> Option<(FlightCondition, Option<Fallback>)> {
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
        let airspeed_m_s = air.airspeed_m_s?;
        let accel = air.specific_force_m_s2;
        let (specific_force_m_s2, steady_attitude_rad, fallback) = if !self.uses_specific_force {
            (accel, None, None)
        } else if self.steady_source {
            // Identified on the steady-flight estimate: always fed it (the accelerometer is
            // not what K was fitted on).
            let fb = attitude.is_none().then_some(Fallback::AttitudeLevel);
            (None, attitude, fb)
        } else if accel.is_some() {
            (accel, None, None)
        } else if let Some(e) = attitude.filter(|_| self.steady_specific_force) {
            (None, Some(e), Some(Fallback::AccelSteady))
        } else {
            (None, None, Some(Fallback::AccelLevel))
        };
        let c = FlightCondition {
            airspeed_m_s,
            density_kg_m3,
            specific_force_m_s2,
            steady_attitude_rad,
        };
        Some((c, fallback))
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
                self.latest.diag = Default::default();
                self.say(now_s, 5, c.text(), out);
                let standing = self.supervisor.state() != SupervisorState::Nominal;
                if !flight_over(reason) && standing {
                    // Closed in flight (low airspeed, EKF, stale data, mode change…): a fault
                    // declared stays declared while nothing can be judged — an upset the fault
                    // caused is no reason to report NOMINAL. Judged again once the gate opens.
                    let text = "FTC: fault held until the detector judges again".into();
                    self.say(now_s, 4, text, out);
                } else if !standing {
                    self.supervisor.reset();
                }
                if reason == Closed::NoAirspeed {
                    let hint = "FTC: min_airspeed_m_s=0 to judge without VFR_HUD";
                    self.say(now_s, 5, hint.into(), out);
                }
            }
        }
        // The flight is over (disarmed, on the ground), whether the gate closed for it or for
        // another reason first: a standing or held fault goes back to NOMINAL, said and logged
        // as a transition like the supervisor's own, so a ground station and the run summary
        // see the state it left.
        let over = !self.phase.conditions_hold() && self.phase.reason().is_some_and(flight_over);
        let from = self.supervisor.state();
        if over && from != SupervisorState::Nominal {
            self.supervisor.reset();
            let sample_t_s = self.ingest.last_sample_us().map(|t| t as f64 * 1e-6);
            self.reports
                .forced_nominal(now_s, sample_t_s, from, "flight over");
            self.reports.drain_into(out);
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
        if let Some((c, fallback)) = self.air_condition(aligned.attitude) {
            self.estimator.set_condition(&c);
            self.diagnoser.set_condition(&c);
            if let Some(fb) = fallback {
                // Said the first time and whenever it differs from the one last said (the reports hold back
                // repeats).
                if self.fallback_said != Some(fb) {
                    self.fallback_said = Some(fb);
                    self.say(t.now_s, 4, fb.text().into(), out);
                }
                self.no_specific_force += 1;
            }
        }
        let gap_reset_s = self.ingest.timing().gap_reset_s;
        let (est, u) = self.estimator.step(
            &EstimatorIn {
                y,
                u_cmd,
                gap_reset_s,
            },
            t,
        );
        self.latest.est = est;
        let input = DiagnoserIn {
            est,
            y,
            u,
            attitude: aligned.attitude.filter(|_| self.attitude_independent()),
            attitude_stale: aligned.attitude_stale,
            run: self.phase.conditions_hold(),
            gap_reset_s,
            calibrating: self.phase.conditions_hold() && !self.phase.open(),
        };
        let diag = self.diagnoser.step(&input, t);
        if !self.phase.open() {
            // Closed (held) or settling (run, output discarded): nothing is judged.
            return;
        }
        self.latest.diag = diag;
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
            builtin_sitl: matches!(
                self.ingest.autopilot(),
                Some((_, _, AutopilotKind::MavftcSitl))
            ),
            autopilot_mode: self.phase_in().mode,
            following: self.output.following(),
            airspeed_m_s: self.ingest.air_data().airspeed_m_s,
        };
        let reference = self.reference.step(&input, t);
        self.latest.reference = reference;
        let input = LawIn {
            reference,
            y,
            diag: self.latest.diag,
            setpoint_in_force: self.output.setpoint_in_force(),
            following: self.output.following(),
            yaw_open: !self.yaw_loop_external
                && !matches!(
                    self.ingest.autopilot(),
                    None | Some((_, _, AutopilotKind::MavftcSitl))
                ),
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
            flying: self.phase.open(),
            autopilot_mode: self.phase_in().mode,
            throttle_frac: self.ingest.air_data().throttle_frac,
            target_fresh: self
                .ingest
                .fresh_target(t.sample_us, super::output::TARGET_FRESH_S)
                .is_some(),
        };
        let sent = self.output.step(&input, t);
        if sent.autopilot_took_over {
            // PX4 flies again before its HEARTBEAT says so: its transient is not a fault.
            self.phase.hold_for_mode_request(t.sample_us);
            tracing::info!("PX4's attitude target is back in OFFBOARD: its own control flies");
        }
        if let Some(mode) = sent.left_offboard {
            let text = format!(
                "mavftc: autopilot left OFFBOARD (custom mode {mode:#x}): its own control flies"
            );
            self.say(t.now_s, 4, text, out);
        }
        if let Some(m) = sent.mode_request {
            out.push(m);
        }
        if sent.engaged {
            self.phase.hold_for_mode_request(t.sample_us);
            let text = "mavftc: setpoint stream running, asking for OFFBOARD".into();
            self.say(t.now_s, 5, text, out);
        }
        if let Some(m) = sent.setpoint {
            out.push(m);
        }
    }
}

/// A closed gate's reason that ends the flight (disarmed, on the ground): the supervisor is
/// reset; any other reason holds its state (see [`Companion::on_gate`]).
fn flight_over(reason: Closed) -> bool {
    matches!(reason, Closed::Disarmed | Closed::OnGround)
}
