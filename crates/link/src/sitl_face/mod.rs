//! The built-in SITL autopilot's MAVLink face (`mavftc sitl`): the pure
//! [`mavftc_sitl::autopilot::Autopilot`] (seed-000 airframe, PI rate autopilot, scenario)
//! behind MAVLink messages. Sans-IO: the caller owns sockets and clocks, hands in decoded
//! [`Inbound`] messages and sends what is pushed to `out`.
//!
//! Modes: AUTO (custom mode 0) flies the scripted profile; OFFBOARD (custom mode 1, entered
//! with MAV_CMD_DO_SET_MODE once setpoints flow) tracks SET_ATTITUDE_TARGET. Losing the
//! setpoints for `offboard_timeout_s` falls back to AUTO and says so in STATUSTEXT.
//!
//! - [`streams`]: the telemetry scheduler (ATTITUDE, HIGHRES_IMU, SERVO_OUTPUT_RAW,
//!   ATTITUDE_TARGET at `stream_rate_hz`; SYS_STATUS and HEARTBEAT at 1 Hz; FTC_FAULT_TRUTH at
//!   10 Hz) and MAV_CMD_SET_MESSAGE_INTERVAL.
//! - [`faults`]: MAV_CMD_INJECT_FAILURE (PX4 semantics), MAV_CMD_FTC_INJECT_FAULT and
//!   MAV_CMD_FTC_CLEAR_FAULTS onto the fault library. Every injection is acknowledged
//!   (COMMAND_ACK) and reported by STATUSTEXT; a refused one gets MAV_RESULT_DENIED and the
//!   reason in STATUSTEXT.
//! - [`truth`]: FTC_FAULT_TRUTH from the injected faults.
//! - [`params`]: the parameter protocol over the autopilot's gains.
//!
//! Lockstep: after an IMU sample the runner may wait for the companion's setpoint computed
//! from it ([`SitlAutopilot::begin_lockstep_wait`]).

mod faults;
mod params;
mod streams;
mod truth;

pub use faults::short;
pub use mavftc_sitl::autopilot::{
    Scenario, ScenarioError, SitlMode, SitlOptions, TrackStats, PHYSICS_DT_S,
};

use super::dialect::MavMessage;
use super::mapping::{self, ids, Inbound};
use mavftc_sitl::autopilot::{Autopilot, StepSample};
use mavftc_sitl::sim::Simulator;
use mavftc_sitl::{Airframe, Vec3};
use streams::Stream;

/// Trace rows reserved at start (a longer trace grows as it fills).
const TRACE_PREALLOC_ROWS: usize = 1 << 16;

/// The SITL autopilot with its MAVLink face.
pub struct SitlAutopilot {
    ap: Autopilot,
    streams: Vec<Stream>,
    params: Vec<(String, f32)>,
    /// Tracking error of the rate loop's reference (the scripted profile) after t = 2 s.
    pub track: TrackStats,
    pub lockstep_waiting: bool,
    /// Lockstep: the time (ms since boot, as in HIGHRES_IMU.time_usec / 1000) of the IMU
    /// sample being waited on. Only a SET_ATTITUDE_TARGET whose `time_boot_ms` equals it (the
    /// companion stamps each setpoint with the time of the sample it was computed from)
    /// releases the wait; others are applied but do not release it.
    pub lockstep_sample_ms: u32,
    /// (system, component) of the sender of the message being handled (ACK target).
    pub sender: (u8, u8),
    pub setpoints_received: u64,
    /// Trace at 50 Hz: (t, true rates, scripted reference rates, mode); at most
    /// `SitlOptions::trace_rows` rows (the first ones), none by default.
    pub trace: Vec<(f64, Vec3, Vec3, u8)>,
    trace_rows: usize,
}

impl SitlAutopilot {
    pub fn new(af: Airframe, opts: SitlOptions) -> Self {
        let streams = streams::default_streams(opts.stream_rate_hz);
        let params = params::table(&af, &opts);
        let trace_rows = opts.trace_rows;
        Self {
            ap: Autopilot::new(af, opts),
            streams,
            params,
            track: TrackStats::default(),
            lockstep_waiting: false,
            lockstep_sample_ms: 0,
            sender: (0, 0),
            setpoints_received: 0,
            trace: Vec::with_capacity(trace_rows.min(TRACE_PREALLOC_ROWS)),
            trace_rows,
        }
    }

    pub fn t_s(&self) -> f64 {
        self.ap.t_s()
    }

    pub fn mode(&self) -> SitlMode {
        self.ap.mode()
    }

    pub fn sim(&self) -> &Simulator {
        self.ap.sim()
    }

    /// One physics step of `PHYSICS_DT_S`; emits STATUSTEXT on an offboard-loss failsafe.
    pub fn step(&mut self, out: &mut Vec<MavMessage>) {
        let s = self.ap.step();
        if s.fell_back {
            out.push(mapping::status_text(
                4,
                &format!(
                    "SITL: offboard setpoints lost > {:.0} ms, back to AUTO",
                    self.ap.options().offboard_timeout_s * 1e3
                ),
            ));
        }
        self.record(&s);
    }

    /// The 50 Hz trace (at most `trace_rows` rows) and the tracking error after t = 2 s.
    fn record(&mut self, s: &StepSample) {
        let k = (s.t_s / PHYSICS_DT_S).round() as u64;
        if k % 20 == 0 && self.trace.len() < self.trace_rows {
            self.trace
                .push((s.t_s, s.rates_rad_s, s.scripted_rad_s, s.mode as u8));
        }
        if s.t_s >= 2.0 {
            self.track.add(&s.rates_rad_s, &s.scripted_rad_s);
        }
    }

    /// Time since boot (ms), truncated from the same µs value the HIGHRES_IMU stream carries.
    fn boot_ms(&self) -> u32 {
        ((self.t_s() * 1e6).round() as u64 / 1000) as u32
    }

    /// Start a lockstep wait for the IMU sample just sent (at the current time).
    pub fn begin_lockstep_wait(&mut self) {
        self.lockstep_waiting = true;
        self.lockstep_sample_ms = self.boot_ms();
    }

    /// Whether the SITL has ever received a setpoint (lockstep starts on the first one).
    pub fn has_setpoint(&self) -> bool {
        self.setpoints_received > 0
    }

    /// Handle one message from a GCS or companion.
    pub fn on_message(&mut self, msg: &Inbound, out: &mut Vec<MavMessage>) {
        match msg {
            Inbound::Command {
                command, params, ..
            } => self.command(*command, params, out),
            Inbound::SetAttitudeTarget {
                time_us,
                rates_rad_s,
                quat,
                ..
            } => {
                self.setpoints_received += 1;
                if self.lockstep_waiting && (*time_us / 1000) as u32 == self.lockstep_sample_ms {
                    self.lockstep_waiting = false;
                }
                self.ap.setpoint(*rates_rad_s, *quat);
            }
            Inbound::ParamRequestList => self.param_list(out),
            Inbound::ParamRequestRead { id, index } => self.param_read(id, *index, out),
            _ => {}
        }
    }

    fn command(&mut self, command: u32, params: &[f32; 7], out: &mut Vec<MavMessage>) {
        match command {
            ids::CMD_INJECT_FAILURE => self.inject_failure(params, out),
            ids::CMD_FTC_INJECT_FAULT => self.ftc_inject(params, out),
            ids::CMD_FTC_CLEAR_FAULTS => self.clear_faults(command, out),
            ids::CMD_DO_SET_MODE => self.set_mode(command, params[1], out),
            ids::CMD_SET_MESSAGE_INTERVAL => self.set_message_interval(command, params, out),
            c => self.ack(c, ids::RESULT_UNSUPPORTED, out),
        }
    }

    /// MAV_CMD_DO_SET_MODE with custom mode `m` (0 AUTO, 1 OFFBOARD).
    fn set_mode(&mut self, command: u32, m: f32, out: &mut Vec<MavMessage>) {
        if m == 1.0 {
            if !self.ap.request_offboard() {
                return self.refuse(command, "OFFBOARD needs a setpoint stream first", out);
            }
            self.ack(command, ids::RESULT_ACCEPTED, out);
            out.push(mapping::status_text(5, "SITL: mode OFFBOARD"));
        } else if m == 0.0 {
            self.ap.set_auto();
            self.ack(command, ids::RESULT_ACCEPTED, out);
            out.push(mapping::status_text(5, "SITL: mode AUTO"));
        } else {
            self.refuse(command, "unknown custom mode (0 AUTO, 1 OFFBOARD)", out);
        }
    }

    fn ack(&self, command: u32, result: u8, out: &mut Vec<MavMessage>) {
        if let Some(m) = mapping::command_ack(command, result, self.sender) {
            out.push(m);
        }
    }

    fn refuse(&self, command: u32, why: &str, out: &mut Vec<MavMessage>) {
        self.ack(command, ids::RESULT_DENIED, out);
        out.push(mapping::status_text(4, &format!("SITL: refused: {why}")));
    }
}
