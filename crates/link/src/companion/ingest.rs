//! Stage 1, ingest and time alignment: decoded messages in, admitted gyro samples with their
//! [`Time`] out.
//!
//! Inputs: [`Inbound`] messages with their sender (system, component) and local arrival time
//! `now_s` (s). Kept: the autopilot found by its heartbeat, the latest servo outputs mapped to
//! surface deflections (rad, airframe order, through each surface's servo calibration), the
//! latest attitude (Euler ZYX, rad) and autopilot rate target (rad/s, FRD), the stream
//! requests and the staleness of the gyro stream.
//!
//! Contracts:
//! - only the autopilot's own telemetry is used (others are counted in `wrong_target`), and no
//!   gyro sample before its heartbeat;
//! - a gyro sample from a worse [`GyroSource`] than one seen within the last second is
//!   dropped; a duplicate timestamp or an older one is dropped; an older one by more than 10 s
//!   is an autopilot reboot and, like a gap longer than `gap_reset_s`, resets the estimators
//!   (the admitted sample then has `dt_s` = 0);
//! - SET_MESSAGE_INTERVAL is asked once a second for each stream until ACKed, 3 tries; an ACK
//!   (which does not name the message) settles the oldest unsettled request;
//! - no admitted gyro sample for `stale_timeout_s` (local time) makes the link stale until the
//!   next one.

use super::{Counters, OutputMode, Stage, Time};
use crate::config::CompanionParams;
use crate::dialect::MavMessage;
use crate::mapping::{self, ids, AutopilotKind, GyroSource, Inbound};
use mavftc_sitl::{Airframe, SurfaceVec, Vec3};

/// A gyro sample as it came (rates in rad/s, FRD; timestamp in µs on the autopilot clock).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroIn {
    pub time_us: u64,
    pub rates_rad_s: Vec3,
    pub source: GyroSource,
}

/// What a non-gyro message led to.
#[derive(Debug, Clone, PartialEq)]
pub enum Observed {
    Nothing,
    /// Something to announce by STATUSTEXT (severity, text).
    Notice(u8, String),
    /// A gyro sample, to be admitted by [`Ingest::step`].
    Gyro(GyroIn),
}

/// An admitted gyro sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Admitted {
    /// The sample's time (`dt_s` from the previous admitted sample; 0 after a reset).
    pub t: Time,
    /// The estimators must be reset before this sample (gap or autopilot reboot).
    pub reset: bool,
    /// The stream was stale after a telemetry loss and is back: announce it.
    pub recovered: bool,
}

#[derive(Debug, Clone, Copy)]
struct StreamRequest {
    id: u32,
    tries: u32,
    last_try_s: f64,
    acked: Option<bool>,
}

/// The ingest stage.
pub struct Ingest {
    p: CompanionParams,
    airframe: Airframe,
    /// Counts the ingest fields of [`Counters`] (the others stay 0 here).
    counters: Counters,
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
}

impl Ingest {
    pub fn new(airframe: &Airframe, p: &CompanionParams) -> Self {
        let streams = [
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
        .collect();
        Self {
            p: *p,
            airframe: airframe.clone(),
            counters: Counters::default(),
            autopilot: None,
            own_ids: (p.system_id, p.component_id),
            streams,
            best_source: None,
            last_gyro_us: None,
            last_gyro_rx_s: None,
            stale: true,
            servo: None,
            attitude: None,
            autopilot_target: None,
        }
    }

    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    pub fn autopilot(&self) -> Option<(u8, u8, AutopilotKind)> {
        self.autopilot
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

    /// The autopilot's (system, component), (1, 1) before its heartbeat.
    pub fn target(&self) -> (u8, u8) {
        self.autopilot.map(|(s, c, _)| (s, c)).unwrap_or((1, 1))
    }

    pub fn stale(&self) -> bool {
        self.stale
    }

    /// Timestamp (µs) of the last admitted gyro sample.
    pub fn last_sample_us(&self) -> Option<u64> {
        self.last_gyro_us
    }

    /// Latest commanded surface deflections (rad), once servo outputs were seen.
    pub fn servo(&self) -> Option<SurfaceVec> {
        self.servo.map(|s| s.1)
    }

    /// Latest attitude (Euler ZYX, rad).
    pub fn attitude(&self) -> Option<Vec3> {
        self.attitude.map(|a| a.1)
    }

    /// Latest autopilot rate target (rad/s).
    pub fn autopilot_target(&self) -> Option<Vec3> {
        self.autopilot_target.map(|t| t.1)
    }

    /// Count a value refused by the mapping.
    pub fn on_rejected(&mut self) {
        self.counters.rejected_values += 1;
    }

    /// Take in one message from system `sys`, component `comp`.
    pub fn observe(&mut self, sys: u8, comp: u8, msg: &Inbound) -> Observed {
        match msg {
            Inbound::Heartbeat {
                autopilot,
                is_vehicle,
                ..
            } => {
                if *is_vehicle && self.autopilot.is_none() {
                    self.autopilot = Some((sys, comp, *autopilot));
                    return Observed::Notice(6, found_text(*autopilot, sys, comp));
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
                self.on_interval_ack(*result)
            }
            Inbound::Servo { time_us, pwm_us } => self.on_servo(*time_us, pwm_us),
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
            } => {
                return Observed::Gyro(GyroIn {
                    time_us: *time_us,
                    rates_rad_s: *rates_rad_s,
                    source: *source,
                })
            }
            _ => {}
        }
        Observed::Nothing
    }

    /// ACKs do not name the message id; assign to the oldest unacked request.
    fn on_interval_ack(&mut self, result: u8) {
        if let Some(s) = self
            .streams
            .iter_mut()
            .find(|s| s.acked.is_none() && s.tries > 0)
        {
            let ok = result == ids::RESULT_ACCEPTED;
            s.acked = Some(ok);
            if ok {
                self.counters.interval_acks_accepted += 1;
            } else {
                self.counters.interval_acks_refused += 1;
            }
        }
    }

    /// Servo outputs to deflections; a PWM value outside a servo's calibration refuses the
    /// whole message (counted), a zero or missing channel leaves its surface at 0.
    fn on_servo(&mut self, time_us: u64, pwm_us: &[u16; 16]) {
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
        self.servo = Some((time_us, u));
    }

    /// Ask for each stream not yet ACKed, once a second, at most 3 times.
    pub fn request_streams(&mut self, now_s: f64, out: &mut Vec<MavMessage>) {
        if self.autopilot.is_none() {
            return;
        }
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

    /// Mark the link stale after `stale_timeout_s` without an admitted sample; the notice to
    /// announce when it just became so.
    pub fn check_stale(&mut self, now_s: f64, mode: OutputMode) -> Option<(u8, String)> {
        let rx = self.last_gyro_rx_s?;
        let lost = !self.stale && now_s - rx > self.p.stale_timeout_s;
        if !lost {
            return None;
        }
        self.stale = true;
        self.counters.telemetry_losses += 1;
        let what = if mode == OutputMode::Monitor {
            "monitoring paused"
        } else {
            "setpoints stopped"
        };
        Some((
            3,
            format!(
                "mavftc: telemetry lost > {:.0} ms, {what}",
                self.p.stale_timeout_s * 1e3
            ),
        ))
    }

    /// Whether a sample from `source` at `now_s` yields to a better source seen within 1 s.
    fn superseded(&mut self, source: GyroSource, now_s: f64) -> bool {
        match self.best_source {
            Some((best, seen)) if source > best && now_s - seen < 1.0 => {
                self.counters.superseded_source += 1;
                return true;
            }
            Some((best, _)) if source <= best => self.best_source = Some((source, now_s)),
            _ => self.best_source = Some((source, now_s)),
        }
        false
    }

    /// (dt_s, reset) of a sample at `time_us` after the last admitted one; None to drop it.
    fn align(&mut self, time_us: u64) -> Option<(f64, bool)> {
        let Some(last) = self.last_gyro_us else {
            return Some((0.0, false));
        };
        if time_us == last {
            self.counters.duplicates += 1;
            return None;
        }
        if time_us < last {
            if last - time_us > 10_000_000 {
                // Autopilot rebooted (its clock restarted): start again.
                self.counters.gap_resets += 1;
                return Some((0.0, true));
            }
            self.counters.out_of_order += 1;
            return None;
        }
        let dt = (time_us - last) as f64 * 1e-6;
        if dt > self.p.gap_reset_s {
            self.counters.gap_resets += 1;
            return Some((0.0, true));
        }
        Some((dt, false))
    }
}

impl Stage for Ingest {
    type In = GyroIn;
    type Out = Option<Admitted>;

    /// Admit a gyro sample arrived at `t.now_s` (or drop it, counted).
    fn step(&mut self, g: &GyroIn, t: Time) -> Option<Admitted> {
        if self.autopilot.is_none() {
            // Wait for the autopilot's heartbeat before trusting any telemetry.
            self.counters.before_heartbeat += 1;
            return None;
        }
        if self.superseded(g.source, t.now_s) {
            return None;
        }
        let (dt_s, reset) = self.align(g.time_us)?;
        self.last_gyro_us = Some(g.time_us);
        self.last_gyro_rx_s = Some(t.now_s);
        self.counters.gyro_samples += 1;
        let recovered = self.stale && self.counters.telemetry_losses > 0;
        self.stale = false;
        Some(Admitted {
            t: Time {
                now_s: t.now_s,
                sample_us: g.time_us,
                dt_s,
            },
            reset,
            recovered,
        })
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
