//! Stage 1, ingest and time alignment: decoded messages in, admitted gyro samples with their
//! [`Time`] out.
//!
//! Inputs: [`Inbound`] messages with their sender (system, component) and local arrival time
//! `now_s` (s). Kept: the autopilot pinned by [`pin`], the latest servo outputs mapped to
//! surface deflections (rad, airframe order, through each surface's servo calibration), the
//! latest attitude (Euler ZYX, rad) and autopilot rate target (rad/s, FRD), each with its
//! sender and timestamp, the stream requests and the staleness of the gyro stream.
//!
//! Contracts (`gap_reset_s`, `max_sample_age_s`, `stale_timeout_s` below are the values in
//! force, [`Ingest::timing`]: the configured ones, raised to a few measured sample intervals
//! on a 20-50 Hz stream, see [`timing`]):
//! - only the pinned autopilot's own telemetry is used ([`pin`]: configured or first vehicle
//!   heartbeat followed by its gyro telemetry, never switched); once pinned, telemetry of
//!   another system or component is counted (`wrong_system`, `wrong_component`, their sum in
//!   `wrong_target`) and dropped, as is, before the pinning, gyro telemetry of a sender other
//!   than the candidates (counted against the oldest); no gyro sample before any vehicle
//!   heartbeat (`before_heartbeat`);
//! - [`Ingest::aligned`]: servo outputs or attitude whose timestamp is further than
//!   `max_sample_age_s` from the gyro sample's are not handed on (counted in `stale_servo`,
//!   `stale_attitude`). SERVO_OUTPUT_RAW carries a 32-bit µs time that wraps every 71.6 min:
//!   a servo time below 2³² is compared with the gyro time modulo 2³²;
//! - a gyro sample from a worse [`GyroSource`] than one seen within the last second is
//!   dropped; a duplicate timestamp or an older one is dropped; an older one by more than 10 s
//!   is an autopilot reboot and, like a gap longer than `gap_reset_s`, resets the estimators
//!   (the admitted sample then has `dt_s` = 0);
//! - SET_MESSAGE_INTERVAL is asked of the autopilot (or its oldest candidate), backed off
//!   to the rate it grants ([`streams`]); an ACK (which does not name the message) from that
//!   sender settles the one request in flight, its STATUSTEXT may name a refused one;
//! - no admitted gyro sample for `stale_timeout_s` (local time) makes the link stale until the
//!   next one;
//! - the flight-phase, air-data and reference messages (HEARTBEAT armed flag, VFR_HUD,
//!   EXTENDED_SYS_STATE, EKF_STATUS_REPORT, SCALED_PRESSURE, PID_TUNING, NAV_CONTROLLER_OUTPUT,
//!   GLOBAL_POSITION_INT) and the gyro sample's accelerometer go to [`air::FlightData`]; only
//!   the pinned autopilot's are handed on ([`Ingest::phase_in`], [`Ingest::air_data`], ...).

use super::{Counters, OutputMode, Stage, Time};
use crate::config::CompanionParams;
use crate::dialect::MavMessage;
use crate::mapping::{ids, AutopilotKind, GyroSource, Inbound};
use mavftc_sitl::{Airframe, SurfaceVec, Vec3};

pub mod air;
mod align;
pub mod pin;
pub mod streams;
pub mod timing;
use air::FlightData;
use align::age_us;
use pin::{Pin, Sender, Source};
use streams::{Outcome, Rates, Streams};

/// A gyro sample as it came (rates in rad/s, FRD; timestamp in µs on the autopilot clock).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroIn {
    pub time_us: u64,
    pub rates_rad_s: Vec3,
    pub source: GyroSource,
    /// Specific force (m/s², body FRD) from the same message, if any.
    pub accel_m_s2: Option<Vec3>,
    /// Sender (system, component).
    pub from: (u8, u8),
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

/// The servo outputs and attitude to use with one gyro sample ([`Ingest::aligned`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aligned {
    /// Commanded deflections (rad): None if never seen from the autopilot or too old.
    pub servo: Option<SurfaceVec>,
    /// Attitude (Euler ZYX, rad): None if never seen from the autopilot or too old.
    pub attitude: Option<Vec3>,
    /// The attitude exists but is too old: the diagnoser must not judge.
    pub attitude_stale: bool,
}

/// A latest value with its sender and timestamp (µs, autopilot clock).
#[derive(Debug, Clone, Copy)]
struct Tagged<T> {
    from: (u8, u8),
    time_us: u64,
    value: T,
}

/// The ingest stage.
pub struct Ingest {
    p: CompanionParams,
    airframe: Airframe,
    /// Counts the ingest fields of [`Counters`] (the others stay 0 here).
    counters: Counters,
    pin: Pin,
    /// The announcement of the pinning, until taken.
    found: Option<(u8, String)>,
    own_ids: (u8, u8),
    streams: Streams,
    best_source: Option<(GyroSource, f64)>,
    last_gyro_us: Option<u64>,
    last_gyro_rx_s: Option<f64>,
    stale: bool,
    servo: Option<Tagged<SurfaceVec>>,
    attitude: Option<Tagged<Vec3>>,
    autopilot_target: Option<Tagged<Vec3>>,
    flight: FlightData,
    /// The limits in force, scaled by the measured sample interval.
    timing: timing::Timing,
}

impl Ingest {
    pub fn new(airframe: &Airframe, p: &CompanionParams) -> Self {
        Self {
            p: p.clone(),
            airframe: airframe.clone(),
            counters: Counters::default(),
            pin: Pin::new(
                p.autopilot_system_id,
                p.autopilot_component_id,
                p.pin_confirm_s,
            ),
            found: None,
            own_ids: (p.system_id, p.component_id),
            streams: Streams::default(),
            best_source: None,
            last_gyro_us: None,
            last_gyro_rx_s: None,
            stale: true,
            servo: None,
            attitude: None,
            autopilot_target: None,
            flight: FlightData::default(),
            timing: timing::Timing::new(p),
        }
    }

    /// The gap reset, staleness and sample-age limits in force ([`timing`]).
    pub fn timing(&self) -> timing::LinkTiming {
        self.timing.effective()
    }

    /// The ingest counters, with the pinning's.
    pub fn counters(&self) -> Counters {
        let s = self.streams.counts();
        Counters {
            foreign_heartbeats: self.pin.counts.foreign_heartbeats,
            candidates_released: self.pin.counts.candidates_released,
            streams_granted: s.granted,
            streams_given_up: s.given_up,
            stream_fast_interval_us: s.fast_interval_us,
            stream_slow_interval_us: s.slow_interval_us,
            ..self.counters
        }
    }

    /// The pinned autopilot (system, component, kind).
    pub fn autopilot(&self) -> Option<(u8, u8, AutopilotKind)> {
        self.pin.pinned().map(|s| (s.sys, s.comp, s.kind))
    }

    /// The announcement of the pinning, once.
    pub fn take_found(&mut self) -> Option<(u8, String)> {
        self.found.take()
    }

    /// Our (system, component) ids as they go on the wire.
    pub fn header_ids(&self) -> (u8, u8) {
        let sys = if self.own_ids.0 == 0 {
            self.pin.primary().map(|a| a.0).unwrap_or(1)
        } else {
            self.own_ids.0
        };
        (sys, self.own_ids.1)
    }

    /// The autopilot's (system, component) (or the oldest candidate's), (1, 1) before any
    /// vehicle heartbeat.
    pub fn target(&self) -> (u8, u8) {
        self.pin.primary().unwrap_or((1, 1))
    }

    pub fn stale(&self) -> bool {
        self.stale
    }

    /// Timestamp (µs) of the last admitted gyro sample.
    pub fn last_sample_us(&self) -> Option<u64> {
        self.last_gyro_us
    }

    /// The value of `v` if the pinned autopilot sent it.
    fn own<T: Copy>(&self, v: Option<Tagged<T>>) -> Option<Tagged<T>> {
        let ap = self.pin.pinned()?;
        v.filter(|v| v.from == (ap.sys, ap.comp))
    }

    /// Latest commanded surface deflections (rad) from the autopilot, whatever their age.
    pub fn servo(&self) -> Option<SurfaceVec> {
        self.own(self.servo).map(|s| s.value)
    }

    /// Latest attitude (Euler ZYX, rad) from the autopilot, whatever its age.
    pub fn attitude(&self) -> Option<Vec3> {
        self.own(self.attitude).map(|a| a.value)
    }

    /// Latest autopilot rate target (rad/s).
    pub fn autopilot_target(&self) -> Option<Vec3> {
        self.own(self.autopilot_target).map(|t| t.value)
    }

    /// The servo outputs and attitude to use with the gyro sample at `sample_us` (µs): those
    /// further than `max_sample_age_s` from it are withheld and counted.
    pub fn aligned(&mut self, sample_us: u64) -> Aligned {
        let max_us = self.timing().max_sample_age_s * 1e6;
        let servo = self.own(self.servo);
        let servo = match servo {
            Some(s) if age_us(sample_us, s.time_us) > max_us => {
                self.counters.stale_servo += 1;
                None
            }
            s => s.map(|s| s.value),
        };
        let (attitude, attitude_stale) = match self.own(self.attitude) {
            Some(a) if age_us(sample_us, a.time_us) > max_us => {
                self.counters.stale_attitude += 1;
                (None, true)
            }
            a => (a.map(|a| a.value), false),
        };
        Aligned {
            servo,
            attitude,
            attitude_stale,
        }
    }

    /// Map servo outputs with these calibrations (airframe order) from now on; the latest
    /// outputs, mapped with the old ones, are dropped.
    pub fn set_servo_calibrations(&mut self, cal: &[mavftc_sitl::airframe::ServoCalibration]) {
        for (s, c) in self.airframe.surfaces.iter_mut().zip(cal) {
            s.servo = *c;
        }
        self.servo = None;
    }

    /// Count a value refused by the mapping.
    pub fn on_rejected(&mut self) {
        self.counters.rejected_values += 1;
    }

    /// Take in one message from system `sys`, component `comp`, arrived at `now_s` (s).
    pub fn observe(&mut self, now_s: f64, sys: u8, comp: u8, msg: &Inbound) -> Observed {
        let from = (sys, comp);
        match msg {
            Inbound::Heartbeat {
                autopilot,
                is_vehicle: true,
                ..
            } => {
                self.flight.observe(from, msg);
                let src = Source {
                    sys,
                    comp,
                    kind: *autopilot,
                };
                if let Some((severity, text)) = self.pin.on_heartbeat(src, now_s) {
                    return Observed::Notice(severity, text);
                }
            }
            Inbound::Gyro {
                time_us,
                rates_rad_s,
                source,
                accel_m_s2,
            } => {
                return Observed::Gyro(GyroIn {
                    time_us: *time_us,
                    rates_rad_s: *rates_rad_s,
                    source: *source,
                    accel_m_s2: *accel_m_s2,
                    from,
                })
            }
            Inbound::Servo { .. } | Inbound::Attitude { .. } | Inbound::AttitudeTarget { .. }
                if !self.admit(sys, comp, now_s) => {}
            Inbound::Servo { time_us, pwm_us } => self.on_servo(from, *time_us, pwm_us),
            Inbound::Attitude { time_us, euler_rad } => {
                self.attitude = Some(Tagged {
                    from,
                    time_us: *time_us,
                    value: *euler_rad,
                })
            }
            Inbound::AttitudeTarget {
                time_us,
                rates_rad_s,
            } => {
                self.autopilot_target = Some(Tagged {
                    from,
                    time_us: *time_us,
                    value: *rates_rad_s,
                })
            }
            Inbound::CommandAck {
                command,
                result,
                target_system,
                target_component,
            } if *command == ids::CMD_SET_MESSAGE_INTERVAL
                && self.pin.primary() == Some(from)
                && (*target_system == 0 || *target_system == self.header_ids().0)
                && (*target_component == 0 || *target_component == self.own_ids.1) =>
            {
                self.on_interval_ack(*result)
            }
            Inbound::StatusText { text, .. } if self.pin.primary() == Some(from) => {
                self.streams.on_text(text)
            }
            other => self.on_flight_data(sys, comp, now_s, other),
        }
        Observed::Nothing
    }

    /// The flight-phase, air-data and reference messages, kept if the sender may be kept.
    fn on_flight_data(&mut self, sys: u8, comp: u8, now_s: f64, msg: &Inbound) {
        let flight = matches!(
            msg,
            Inbound::VfrHud { .. }
                | Inbound::ExtendedSysState { .. }
                | Inbound::EkfStatus { .. }
                | Inbound::PidTuning { .. }
                | Inbound::NavController { .. }
                | Inbound::Pressure { .. }
                | Inbound::GlobalPosition { .. }
                | Inbound::CurrentMode { .. }
        );
        if flight && self.admit(sys, comp, now_s) {
            self.flight.observe((sys, comp), msg);
        }
    }

    /// Whether telemetry from (`sys`, `comp`) may be kept: anyone's before the pinning (it is
    /// used only if the autopilot sent it), only the autopilot's after; others counted.
    fn admit(&mut self, sys: u8, comp: u8, now_s: f64) -> bool {
        match self.pin.sender(sys, comp, now_s) {
            Sender::Autopilot | Sender::Candidate | Sender::Unknown => true,
            Sender::WrongSystem => {
                self.counters.wrong_system += 1;
                self.counters.wrong_target += 1;
                false
            }
            Sender::WrongComponent => {
                self.counters.wrong_component += 1;
                self.counters.wrong_target += 1;
                false
            }
        }
    }

    fn on_interval_ack(&mut self, result: u8) {
        match self.streams.on_ack(result, &self.rates()) {
            Some(true) => self.counters.interval_acks_accepted += 1,
            Some(false) => self.counters.interval_acks_refused += 1,
            None => {}
        }
    }

    /// Servo outputs to deflections; a PWM value outside a servo's calibration refuses the
    /// whole message (counted), a zero or missing channel leaves its surface at 0.
    fn on_servo(&mut self, from: (u8, u8), time_us: u64, pwm_us: &[u16; 16]) {
        let mut u = SurfaceVec::zeros();
        for (j, s) in self.airframe.surfaces.iter().enumerate() {
            let ch = s.servo.channel as usize;
            match pwm_us.get(ch.wrapping_sub(1)).copied() {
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
        self.servo = Some(Tagged {
            from,
            time_us,
            value: u,
        });
    }

    /// The stream requests ([`streams`]).
    pub fn streams(&self) -> &Streams {
        &self.streams
    }

    fn rates(&self) -> Rates {
        Rates {
            fast_hz: self.p.stream_rate_hz,
            slow_hz: self.p.slow_stream_rate_hz,
            min_hz: self.p.stream_min_rate_hz,
        }
    }

    /// Ask for each stream not yet settled ([`streams`]), of the autopilot or else of the
    /// oldest candidate; candidates without telemetry for `pin_confirm_s` are released here.
    /// The outcome, once every request is settled.
    pub fn request_streams(&mut self, now_s: f64, out: &mut Vec<MavMessage>) -> Option<Outcome> {
        self.pin.expire(now_s);
        let target = self.pin.primary()?;
        let rates = self.rates();
        self.streams.request(now_s, target, &rates, out)
    }

    /// Mark the link stale after `stale_timeout_s` without an admitted sample; the notice to
    /// announce when it just became so.
    pub fn check_stale(&mut self, now_s: f64, mode: OutputMode) -> Option<(u8, String)> {
        let rx = self.last_gyro_rx_s?;
        let stale_timeout_s = self.timing().stale_timeout_s;
        let lost = !self.stale && now_s - rx > stale_timeout_s;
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
                stale_timeout_s * 1e3
            ),
        ))
    }
}

impl Stage for Ingest {
    type In = GyroIn;
    type Out = Option<Admitted>;

    /// Admit a gyro sample arrived at `t.now_s` (or drop it, counted).
    fn step(&mut self, g: &GyroIn, t: Time) -> Option<Admitted> {
        let (sys, comp) = g.from;
        match self.pin.sender(sys, comp, t.now_s) {
            Sender::Autopilot => {}
            Sender::Candidate => self.found = self.pin.confirm(sys, comp, t.now_s),
            Sender::Unknown => {
                // No vehicle heartbeat from this sender: not trusted.
                self.counters.before_heartbeat += 1;
                return None;
            }
            Sender::WrongSystem | Sender::WrongComponent => {
                self.admit(sys, comp, t.now_s);
                return None;
            }
        }
        if self.superseded(g.source, t.now_s) {
            return None;
        }
        let (dt_s, reset) = self.align(g.time_us)?;
        self.last_gyro_us = Some(g.time_us);
        self.last_gyro_rx_s = Some(t.now_s);
        self.counters.gyro_samples += 1;
        self.flight.on_sample(g.from, g.time_us, g.accel_m_s2);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::companion::Companion;
    use crate::config::Config;
    use crate::dialect::MavMessage;

    fn comp(mode: OutputMode, sets: &[&str]) -> Companion {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let cfg = Config::load(None, &sets).unwrap();
        Companion::new(Airframe::cao2019(), &cfg, mode).unwrap()
    }

    fn heartbeat(c: &mut Companion, now: f64, sys: u8, comp: u8, out: &mut Vec<MavMessage>) {
        let hb = Inbound::Heartbeat {
            autopilot: AutopilotKind::Px4,
            is_vehicle: true,
            custom_mode: 0,
            armed: true,
            system_status: 4,
        };
        c.on_message(now, sys, comp, &hb, out);
    }

    /// A gyro sample; what the companion sent in answer.
    fn gyro(c: &mut Companion, now: f64, from: (u8, u8), t_us: u64, p: f64) -> Vec<MavMessage> {
        let g = Inbound::Gyro {
            time_us: t_us,
            rates_rad_s: Vec3::new(p, 0.0, 0.0),
            source: GyroSource::HighresImu,
            accel_m_s2: None,
        };
        let mut out = Vec::new();
        c.on_message(now, from.0, from.1, &g, &mut out);
        out
    }

    fn servo(c: &mut Companion, now: f64, from: (u8, u8), t_us: u64, pwm: u16) {
        let s = Inbound::Servo {
            time_us: t_us,
            pwm_us: [pwm; 16],
        };
        c.on_message(now, from.0, from.1, &s, &mut Vec::new());
    }

    fn texts(out: &[MavMessage]) -> Vec<String> {
        out.iter()
            .filter_map(|m| match m {
                MavMessage::STATUSTEXT(t) => Some(t.text.to_str().unwrap_or("").to_string()),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn a_foreign_first_heartbeat_does_not_take_the_autopilots_place() {
        let mut c = comp(OutputMode::Rates, &[]);
        let mut out = Vec::new();
        heartbeat(&mut c, 0.0, 2, 1, &mut out);
        heartbeat(&mut c, 0.1, 1, 1, &mut out);
        assert_eq!(c.autopilot(), None);
        gyro(&mut c, 0.2, (1, 1), 1_000, 0.01);
        assert_eq!(c.autopilot().map(|a| (a.0, a.1)), Some((1, 1)));
        gyro(&mut c, 0.3, (2, 1), 5_000, 0.5);
        gyro(&mut c, 0.3, (1, 1), 5_000, 0.01);
        heartbeat(&mut c, 1.0, 2, 1, &mut out);
        heartbeat(&mut c, 2.0, 2, 1, &mut out);
        let k = c.counters();
        assert_eq!(k.gyro_samples, 2);
        assert_eq!(
            (k.wrong_system, k.wrong_component, k.wrong_target),
            (1, 0, 1)
        );
        assert_eq!(k.foreign_heartbeats, 2);
        let t = texts(&out);
        assert_eq!(
            t.iter()
                .filter(|t| t.contains("ignoring vehicle sys 2"))
                .count(),
            1,
            "{t:?}"
        );
        assert_eq!(k.setpoints_sent, 2);
    }

    #[test]
    fn the_configured_autopilot_is_the_only_one() {
        let mut c = comp(
            OutputMode::Monitor,
            &[
                "companion.autopilot_system_id=3",
                "companion.autopilot_component_id=1",
            ],
        );
        let mut out = Vec::new();
        heartbeat(&mut c, 0.0, 1, 1, &mut out);
        gyro(&mut c, 0.1, (1, 1), 1_000, 0.0);
        assert_eq!(c.autopilot(), None);
        assert_eq!(c.counters().before_heartbeat, 1);
        heartbeat(&mut c, 0.2, 3, 1, &mut out);
        out.extend(gyro(&mut c, 0.3, (3, 1), 2_000, 0.0));
        assert_eq!(c.autopilot().map(|a| (a.0, a.1)), Some((3, 1)));
        assert!(texts(&out)
            .iter()
            .any(|t| t.contains("found PX4 (sys 3 comp 1)")));
    }

    #[test]
    fn another_components_telemetry_is_ignored_and_counted() {
        let mut c = comp(OutputMode::Monitor, &[]);
        let mut out = Vec::new();
        heartbeat(&mut c, 0.0, 1, 1, &mut out);
        for k in 0..50u64 {
            let (now, t) = (k as f64 * 0.004, 1_000 + k * 4_000);
            servo(&mut c, now, (1, 1), t, 1500);
            gyro(&mut c, now, (1, 1), t, 0.0);
            servo(&mut c, now, (1, 99), t, 2000);
            gyro(&mut c, now, (1, 99), t + 1, 3.0);
        }
        let k = c.counters();
        assert_eq!(k.gyro_samples, 50);
        assert_eq!(k.wrong_component, 2 * 50, "{k:?}");
        assert_eq!(k.wrong_system, 0);
        assert_eq!(c.ingest.servo(), Some(SurfaceVec::zeros()));
        assert_eq!(k.stale_servo, 0);
    }

    #[test]
    fn stale_servo_outputs_hold_the_estimator_and_stale_attitude_the_diagnosis() {
        // The airframe's channel map: no autopilot answers parameters here.
        let mut c = comp(OutputMode::Monitor, &["companion.channel_map=\"airframe\""]);
        let mut out = Vec::new();
        heartbeat(&mut c, 0.0, 1, 1, &mut out);
        servo(&mut c, 0.0, (1, 1), 1_000, 1900);
        let att = Inbound::Attitude {
            time_us: 1_000,
            euler_rad: Vec3::zeros(),
        };
        c.on_message(0.0, 1, 1, &att, &mut out);
        gyro(&mut c, 0.0, (1, 1), 1_000, 0.0);
        gyro(&mut c, 0.004, (1, 1), 5_000, 0.0);
        let f = c.fault_estimate();
        // 100 ms later (the limit) still used; beyond it withheld and counted.
        gyro(&mut c, 0.1, (1, 1), 101_000, 0.0);
        assert_eq!(
            (c.counters().stale_servo, c.counters().stale_attitude),
            (0, 0)
        );
        assert_ne!(c.fault_estimate(), f);
        let f = c.fault_estimate();
        for k in 1..=20u64 {
            gyro(
                &mut c,
                0.1 + k as f64 * 0.004,
                (1, 1),
                101_000 + k * 4_000,
                0.0,
            );
        }
        assert_eq!(c.counters().stale_servo, 20);
        assert_eq!(c.fault_estimate(), f, "the estimator held");
        // Fresh servo outputs, old attitude: the estimator runs, the diagnoser holds.
        servo(&mut c, 0.2, (1, 1), 185_000, 1900);
        gyro(&mut c, 0.2, (1, 1), 185_000, 0.0);
        assert_ne!(c.fault_estimate(), f);
        assert_eq!(c.counters().stale_attitude, 21);
    }

    #[test]
    fn ages_are_overflow_safe_and_follow_the_32_bit_servo_clock() {
        assert_eq!(age_us(5_000, 1_000), 4_000.0);
        assert_eq!(age_us(1_000, 5_000), 4_000.0);
        // SERVO_OUTPUT_RAW time_usec wrapped: 2³² + 500 µs against 4 294 966 296 (2³² − 1000).
        assert_eq!(age_us((1 << 32) + 500, (1 << 32) - 1000), 1_500.0);
        assert_eq!(age_us((1 << 32) + 500, 4_000), 3_500.0);
        assert!(age_us(u64::MAX, (1 << 40) + 1) > 1e18);
        assert_eq!(age_us(u64::MAX, u64::MAX), 0.0);
    }

    #[test]
    fn wire_timestamps_near_the_top_of_the_clock_do_not_panic() {
        let mut c = comp(OutputMode::Rates, &[]);
        let mut out = Vec::new();
        heartbeat(&mut c, 0.0, 1, 1, &mut out);
        for (k, t) in [u64::MAX - 8_000, u64::MAX - 4_000, u64::MAX, 0, 4_000]
            .into_iter()
            .enumerate()
        {
            let now = k as f64 * 0.004;
            let s = Inbound::Servo {
                time_us: t,
                pwm_us: [1500; 16],
            };
            c.on_message(now, 1, 1, &s, &mut out);
            gyro(&mut c, now, (1, 1), t, 0.0);
            c.on_tick(now, &mut out);
        }
        // MAX − 8000, − 4000, MAX admitted; 0 is a reboot (reset), 4000 follows it.
        assert_eq!(c.counters().gyro_samples, 5);
        assert_eq!(c.counters().gap_resets, 1);
        assert_eq!(c.counters().faults_declared, 0);
    }
}

#[cfg(test)]
mod timing_tests {
    //! The limits in force at 40 Hz (ArduPlane), through the companion.
    use super::*;
    use crate::companion::Companion;
    use crate::config::Config;

    /// Limits set below 3-5 periods of 40 Hz, so the measured interval must raise them.
    fn comp() -> Companion {
        let sets = [
            "companion.gap_reset_s=0.03",
            "companion.stale_timeout_s=0.05",
            "companion.max_sample_age_s=0.03",
        ];
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let cfg = Config::load(None, &sets).unwrap();
        let mut c = Companion::new(Airframe::cao2019(), &cfg, OutputMode::Monitor).unwrap();
        let hb = Inbound::Heartbeat {
            autopilot: AutopilotKind::Px4,
            is_vehicle: true,
            custom_mode: 0,
            armed: true,
            system_status: 4,
        };
        c.on_message(0.0, 1, 1, &hb, &mut Vec::new());
        c
    }

    /// A gyro sample at `t_us`, arrived at the same local time.
    fn gyro(c: &mut Companion, t_us: u64) {
        let g = Inbound::Gyro {
            time_us: t_us,
            rates_rad_s: Vec3::new(0.0, 0.0, 0.0),
            source: GyroSource::HighresImu,
            accel_m_s2: None,
        };
        c.on_message(t_us as f64 * 1e-6, 1, 1, &g, &mut Vec::new());
    }

    /// 40 Hz samples from `t_us` for `n` periods; the last timestamp.
    fn at_40_hz(c: &mut Companion, t_us: u64, n: u64) -> u64 {
        for i in 0..n {
            gyro(c, t_us + i * 25_000);
        }
        t_us + (n - 1) * 25_000
    }

    #[test]
    fn at_40_hz_a_41_ms_jitter_gap_does_not_reset_and_a_half_second_gap_does() {
        let mut c = comp();
        let t = at_40_hz(&mut c, 1_000_000, 20);
        let e = c.ingest.timing();
        assert!((e.gap_reset_s - 0.075).abs() < 1e-9, "{e:?}");
        assert!((e.max_sample_age_s - 0.075).abs() < 1e-9, "{e:?}");
        assert!((e.stale_timeout_s - 0.125).abs() < 1e-9, "{e:?}");
        let t = at_40_hz(&mut c, t + 41_000, 10);
        assert_eq!(c.counters().gap_resets, 0);
        at_40_hz(&mut c, t + 500_000, 10);
        assert_eq!(c.counters().gap_resets, 1);
        assert_eq!(c.counters().gyro_samples, 40);
    }

    #[test]
    fn at_40_hz_staleness_and_sample_age_follow_the_measured_interval() {
        let mut c = comp();
        let t = at_40_hz(&mut c, 1_000_000, 20);
        // Servo outputs 60 ms from the gyro sample: within 3 periods, handed on.
        let s = Inbound::Servo {
            time_us: t - 60_000,
            pwm_us: [1500; 16],
        };
        c.on_message(t as f64 * 1e-6, 1, 1, &s, &mut Vec::new());
        let aligned = c.ingest.aligned(t);
        assert!(aligned.servo.is_some());
        assert_eq!(c.counters().stale_servo, 0);
        // 100 ms without a sample: under 5 periods, not lost; 200 ms: lost.
        let last_s = t as f64 * 1e-6;
        c.on_tick(last_s + 0.1, &mut Vec::new());
        assert_eq!(c.counters().telemetry_losses, 0);
        c.on_tick(last_s + 0.2, &mut Vec::new());
        assert_eq!(c.counters().telemetry_losses, 1);
    }
}
