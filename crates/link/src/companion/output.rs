//! Stage 8, output: the corrected rate setpoint in, the messages for the vehicle out.
//!
//! Input: the setpoint (rad/s, FRD), the gyro, the latest attitude (Euler ZYX, rad) and
//! autopilot rate target, the engagement time, the autopilot found and its ids, at the
//! sample's [`Time`]. Output: at most one mode request (COMMAND_LONG) and one setpoint
//! (SET_ATTITUDE_TARGET), in that order, so that a lockstep SITL sees both at the same step.
//!
//! - `monitor`: nothing is sent; the setpoint in force (the rate-loop observer's input) is
//!   the autopilot's own rate target, or the gyro until one came.
//! - `rates`: the body-rate setpoint, every sample.
//! - `attitude`: the attitude reached after `attitude_lead_s` at the setpoint rates from the
//!   latest attitude (as a quaternion); nothing until an attitude came.
//! - `companion.engage`: once, 0.5 s (sample time) after engagement and with a setpoint going
//!   out, ask for OFFBOARD (mavftc SITL custom mode 1, PX4 main mode 6; never ArduPilot or an
//!   unknown autopilot).
//!
//! A setpoint's `time_boot_ms` is the autopilot's time (ms) of the gyro sample it was computed
//! from, so that a receiver can tell which sample it answers (our lockstep SITL waits on it;
//! PX4 and ArduPilot ignore the field of SET_ATTITUDE_TARGET).

use super::{OutputMode, Stage, Time};
use crate::config::CompanionParams;
use crate::dialect::MavMessage;
use crate::mapping::{self, ids, AutopilotKind};
use mavftc_sitl::kinematics::quat_from_euler;
use mavftc_sitl::Vec3;
use nalgebra::UnitQuaternion;

/// Input of [`Output::step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutputIn {
    /// Corrected rate setpoint (rad/s).
    pub setpoint: Vec3,
    /// Measured rates (rad/s).
    pub y: Vec3,
    /// Latest attitude (Euler ZYX, rad).
    pub attitude: Option<Vec3>,
    /// Latest autopilot rate target (rad/s).
    pub autopilot_target: Option<Vec3>,
    /// Sample time (µs) of engagement.
    pub engaged_at_us: Option<u64>,
    pub autopilot: Option<(u8, u8, AutopilotKind)>,
    /// The autopilot's (system, component).
    pub target: (u8, u8),
}

/// Output of [`Output::step`].
#[derive(Debug, Clone, PartialEq)]
pub struct Sent {
    /// The OFFBOARD request, if one goes out now.
    pub mode_request: Option<MavMessage>,
    /// Whether the OFFBOARD request was made now (announced by STATUSTEXT).
    pub engaged: bool,
    pub setpoint: Option<MavMessage>,
}

/// The output stage.
pub struct Output {
    p: CompanionParams,
    mode: OutputMode,
    engage_sent: bool,
    setpoint_in_force: Vec3,
    setpoints_sent: u64,
}

impl Output {
    pub fn new(p: &CompanionParams, mode: OutputMode) -> Self {
        Self {
            p: p.clone(),
            mode,
            engage_sent: false,
            setpoint_in_force: Vec3::zeros(),
            setpoints_sent: 0,
        }
    }

    /// The rate setpoint the autopilot follows (rad/s): the last one sent, or in `monitor`
    /// its own target.
    pub fn setpoint_in_force(&self) -> Vec3 {
        self.setpoint_in_force
    }

    pub fn setpoints_sent(&self) -> u64 {
        self.setpoints_sent
    }

    /// The OFFBOARD request once it is due (see the module doc).
    fn maybe_engage(&mut self, input: &OutputIn, time_us: u64, sent: &mut Sent) {
        if !self.p.engage || self.engage_sent {
            return;
        }
        let Some(t0) = input.engaged_at_us else {
            return;
        };
        if time_us.saturating_sub(t0) < 500_000 {
            return;
        }
        let Some((_, _, kind)) = input.autopilot else {
            return;
        };
        let custom = match kind {
            AutopilotKind::MavftcSitl => 1.0,
            AutopilotKind::Px4 => 6.0,
            _ => return,
        };
        self.engage_sent = true;
        sent.mode_request = mapping::command_long(
            input.target,
            ids::CMD_DO_SET_MODE,
            [1.0, custom, 0.0, 0.0, 0.0, 0.0, 0.0],
        );
        sent.engaged = true;
    }
}

impl Stage for Output {
    type In = OutputIn;
    type Out = Sent;

    fn step(&mut self, input: &OutputIn, t: Time) -> Sent {
        let time_us = t.sample_us;
        let mut sent = Sent {
            mode_request: None,
            engaged: false,
            setpoint: None,
        };
        match self.mode {
            OutputMode::Monitor => {
                self.setpoint_in_force = input.autopilot_target.unwrap_or(input.y);
            }
            OutputMode::Rates => {
                self.maybe_engage(input, time_us, &mut sent);
                sent.setpoint = Some(mapping::set_rates(
                    sample_ms(time_us),
                    input.target,
                    &input.setpoint,
                ));
                self.setpoints_sent += 1;
                self.setpoint_in_force = input.setpoint;
            }
            OutputMode::Attitude => {
                if let Some(e) = input.attitude {
                    let q = quat_from_euler(&e)
                        * UnitQuaternion::from_scaled_axis(input.setpoint * self.p.attitude_lead_s);
                    let qq = q.into_inner();
                    self.maybe_engage(input, time_us, &mut sent);
                    sent.setpoint = Some(mapping::set_attitude(
                        sample_ms(time_us),
                        input.target,
                        [qq.w as f32, qq.i as f32, qq.j as f32, qq.k as f32],
                    ));
                    self.setpoints_sent += 1;
                    self.setpoint_in_force = input.setpoint;
                }
            }
        }
        sent
    }
}

/// `time_boot_ms` of a setpoint: the sample's autopilot time in ms.
fn sample_ms(time_us: u64) -> u32 {
    (time_us / 1000) as u32
}
