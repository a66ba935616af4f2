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
//! - `companion.engage`: once setpoints have gone out for `companion.engage_delay_s` (sample
//!   time) with the flight-phase gate open (armed, in flight, settled: never on the ground),
//!   ask for OFFBOARD (mavftc SITL custom mode 1, PX4 main mode 6; never ArduPilot or
//!   an unknown autopilot). Once the autopilot has been seen in OFFBOARD, a later mode
//!   (HEARTBEAT or CURRENT_MODE `custom_mode`: its offboard-loss failsafe, a pilot's switch;
//!   a real change however short, CURRENT_MODE carries ones HEARTBEAT may skip) is reported
//!   once per departure ([`Sent::left_offboard`]); setpoints keep going out, the request is not
//!   repeated (taking control back is the pilot's or the ground station's decision).
//! - Following: whether the autopilot flies the companion's setpoints ([`Output::following`]).
//!   Beside PX4 only while it is in OFFBOARD (main mode 6 of the latest HEARTBEAT or
//!   CURRENT_MODE), or within [`REQUEST_FOLLOW_S`] of the companion's OFFBOARD request (a
//!   HEARTBEAT that shows the switch comes up to a period late); every other autopilot: always (unchanged behaviour).
//!   While not following, the setpoint in force (the rate-loop observer's input) is the
//!   autopilot's own rate target, as in `monitor`, and the reference and the law track the
//!   aircraft (see `reference.rs`, `control_law.rs`), so that OFFBOARD starts without a bump.
//! - PX4 taking control back, `rates`: in OFFBOARD rate control PX4's attitude controller
//!   does not run and its ATTITUDE_TARGET stops (PX4 v1.16's behaviour); its return while
//!   PX4 was following — fresh within [`TARGET_FRESH_S`] after having been absent — means PX4
//!   flies again (an RTL, a failsafe), up to a HEARTBEAT period before the HEARTBEAT says so:
//!   [`Sent::autopilot_took_over`], once per return (the gate holds judgement as for a mode
//!   change).
//! - Thrust, `rates`/`attitude` beside PX4: the throttle the autopilot flew before OFFBOARD (VFR_HUD
//!   throttle, the last one seen outside OFFBOARD) goes out with the rates — a fixed-wing PX4
//!   in OFFBOARD rate control takes the setpoint's thrust as its throttle and cuts the motor
//!   when it is ignored; no throttle seen yet: ignored. Other autopilots: thrust ignored.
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
    /// The flight-phase gate is open (armed, in flight, settled).
    pub flying: bool,
    /// The autopilot's flight mode (HEARTBEAT / CURRENT_MODE custom_mode), if known.
    pub autopilot_mode: Option<u32>,
    /// The autopilot's throttle (VFR_HUD, 0..1), if known.
    pub throttle_frac: Option<f64>,
    /// An autopilot ATTITUDE_TARGET no older than [`TARGET_FRESH_S`].
    pub target_fresh: bool,
}

/// Output of [`Output::step`].
#[derive(Debug, Clone, PartialEq)]
pub struct Sent {
    /// The OFFBOARD request, if one goes out now.
    pub mode_request: Option<MavMessage>,
    /// Whether the OFFBOARD request was made now (announced by STATUSTEXT).
    pub engaged: bool,
    pub setpoint: Option<MavMessage>,
    /// The autopilot has just left OFFBOARD for this custom_mode.
    pub left_offboard: Option<u32>,
    /// PX4's ATTITUDE_TARGET has come back while it was following (module doc).
    pub autopilot_took_over: bool,
}

/// The output stage.
pub struct Output {
    p: CompanionParams,
    mode: OutputMode,
    engage_sent: bool,
    /// The autopilot is in the OFFBOARD mode the request asked for.
    in_offboard: bool,
    /// Sample time (µs) since which setpoints go out with the gate open.
    flying_since_us: Option<u64>,
    /// The autopilot's throttle outside OFFBOARD, for PX4's thrust.
    held_throttle: Option<f64>,
    /// Sample time (µs) of the OFFBOARD request.
    requested_at_us: Option<u64>,
    following: bool,
    /// PX4's ATTITUDE_TARGET went quiet while following in OFFBOARD.
    target_quiet: bool,
    setpoint_in_force: Vec3,
    setpoints_sent: u64,
}

impl Output {
    pub fn new(p: &CompanionParams, mode: OutputMode) -> Self {
        Self {
            p: p.clone(),
            mode,
            engage_sent: false,
            in_offboard: false,
            flying_since_us: None,
            held_throttle: None,
            requested_at_us: None,
            following: true,
            target_quiet: false,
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

    /// Whether the autopilot flew the companion's setpoints at the last sample (module doc).
    pub fn following(&self) -> bool {
        self.following
    }

    fn update_following(&mut self, input: &OutputIn, time_us: u64) {
        self.following = match input.autopilot {
            Some((_, _, AutopilotKind::Px4)) => {
                let recent = self
                    .requested_at_us
                    .is_some_and(|t0| (time_us.saturating_sub(t0) as f64) < REQUEST_FOLLOW_S * 1e6);
                self.in_offboard || recent
            }
            _ => true,
        };
    }

    /// The thrust to send (module doc): PX4 only, the throttle held from outside OFFBOARD.
    fn thrust(&mut self, input: &OutputIn) -> Option<f64> {
        if !self.in_offboard && input.throttle_frac.is_some() {
            self.held_throttle = input.throttle_frac;
        }
        let px4 = matches!(input.autopilot, Some((_, _, AutopilotKind::Px4)));
        self.held_throttle.filter(|_| px4)
    }

    /// PX4's attitude target back after a quiet spell in OFFBOARD (module doc).
    fn watch_takeover(&mut self, input: &OutputIn, sent: &mut Sent) {
        let px4 = matches!(input.autopilot, Some((_, _, AutopilotKind::Px4)));
        if !(px4 && self.in_offboard && self.mode == OutputMode::Rates) {
            self.target_quiet = false;
            return;
        }
        if !input.target_fresh {
            self.target_quiet = true;
        } else if self.target_quiet {
            self.target_quiet = false;
            sent.autopilot_took_over = true;
        }
    }

    /// The setpoint the autopilot follows: ours when following, else its own target.
    fn in_force(&self, input: &OutputIn) -> Vec3 {
        if self.following {
            input.setpoint
        } else {
            input.autopilot_target.unwrap_or(input.y)
        }
    }

    /// The OFFBOARD request once it is due (see the module doc).
    fn maybe_engage(&mut self, input: &OutputIn, time_us: u64, sent: &mut Sent) {
        if !self.p.engage || self.engage_sent {
            return;
        }
        if input.engaged_at_us.is_none() || !input.flying {
            self.flying_since_us = None;
            return;
        }
        let t0 = *self.flying_since_us.get_or_insert(time_us);
        if (time_us.saturating_sub(t0) as f64) < self.p.engage_delay_s * 1e6 {
            return;
        }
        let Some((_, _, kind)) = input.autopilot else {
            return;
        };
        let Some(custom) = offboard_mode(kind) else {
            return;
        };
        self.engage_sent = true;
        self.requested_at_us = Some(time_us);
        sent.mode_request = mapping::command_long(
            input.target,
            ids::CMD_DO_SET_MODE,
            [1.0, custom.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        );
        sent.engaged = true;
    }

    /// Entry into / departure from the requested OFFBOARD mode, as the latest HEARTBEAT or
    /// CURRENT_MODE tells.
    fn watch_offboard(&mut self, input: &OutputIn, sent: &mut Sent) {
        let (Some(mode), Some((_, _, kind))) = (input.autopilot_mode, input.autopilot) else {
            return;
        };
        let Some((_, custom)) = offboard_mode(kind) else {
            return;
        };
        let now_offboard = match kind {
            AutopilotKind::Px4 => (mode >> 16) & 0xFF == custom,
            _ => mode == custom,
        };
        if self.engage_sent && self.in_offboard && !now_offboard {
            sent.left_offboard = Some(mode);
        }
        self.in_offboard = now_offboard;
    }
}

/// An ATTITUDE_TARGET no older than this (s, gyro clock) counts as streaming.
pub const TARGET_FRESH_S: f64 = 0.05;

/// After an OFFBOARD request, the autopilot counts as following for this long (s, sample
/// time) even before the mode shows the switch (PX4 and ArduPilot send HEARTBEAT at 1 Hz; an
/// autopilot without CURRENT_MODE shows it only there).
pub const REQUEST_FOLLOW_S: f64 = 1.5;

/// The OFFBOARD mode of an autopilot: (DO_SET_MODE param 2, the mode number it reports: PX4's
/// main mode in custom_mode bits 16..24, the built-in SITL's custom_mode).
fn offboard_mode(kind: AutopilotKind) -> Option<(f32, u32)> {
    match kind {
        AutopilotKind::MavftcSitl => Some((1.0, 1)),
        AutopilotKind::Px4 => Some((6.0, 6)),
        _ => None,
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
            left_offboard: None,
            autopilot_took_over: false,
        };
        if self.mode != OutputMode::Monitor {
            self.watch_offboard(input, &mut sent);
            self.watch_takeover(input, &mut sent);
        }
        match self.mode {
            OutputMode::Monitor => {
                self.setpoint_in_force = input.autopilot_target.unwrap_or(input.y);
            }
            OutputMode::Rates => {
                self.maybe_engage(input, time_us, &mut sent);
                self.update_following(input, time_us);
                let thrust = self.thrust(input);
                sent.setpoint = Some(mapping::set_rates_thrust(
                    sample_ms(time_us),
                    input.target,
                    &input.setpoint,
                    thrust,
                ));
                self.setpoints_sent += 1;
                self.setpoint_in_force = self.in_force(input);
            }
            OutputMode::Attitude => {
                if let Some(e) = input.attitude {
                    let q = quat_from_euler(&e)
                        * UnitQuaternion::from_scaled_axis(input.setpoint * self.p.attitude_lead_s);
                    let qq = q.into_inner();
                    self.maybe_engage(input, time_us, &mut sent);
                    self.update_following(input, time_us);
                    let thrust = self.thrust(input);
                    sent.setpoint = Some(mapping::set_attitude_thrust(
                        sample_ms(time_us),
                        input.target,
                        [qq.w as f32, qq.i as f32, qq.j as f32, qq.k as f32],
                        thrust,
                    ));
                    self.setpoints_sent += 1;
                    self.setpoint_in_force = self.in_force(input);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    const PX4_LOITER: u32 = 4 << 16 | 3 << 24;
    const PX4_OFFBOARD: u32 = 6 << 16;

    fn at(ms: u64) -> Time {
        Time {
            now_s: ms as f64 * 1e-3,
            sample_us: ms * 1000,
            dt_s: 0.004,
        }
    }

    fn input(flying: bool, mode: u32) -> OutputIn {
        OutputIn {
            setpoint: Vec3::new(0.1, 0.0, 0.0),
            y: Vec3::zeros(),
            attitude: Some(Vec3::zeros()),
            autopilot_target: Some(Vec3::new(0.0, 0.2, 0.0)),
            engaged_at_us: Some(0),
            autopilot: Some((1, 1, AutopilotKind::Px4)),
            target: (1, 1),
            flying,
            autopilot_mode: Some(mode),
            throttle_frac: Some(0.7),
            target_fresh: true,
        }
    }

    fn thrust(m: &Option<MavMessage>) -> Option<f32> {
        match m {
            Some(MavMessage::SET_ATTITUDE_TARGET(s)) => {
                let ignored = s.type_mask.contains(
                    crate::dialect::AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE,
                );
                (!ignored).then_some(s.thrust)
            }
            _ => None,
        }
    }

    /// Beside PX4: no OFFBOARD request on the ground, one after `engage_delay_s` in flight;
    /// PX4's loiter throttle goes out as thrust; the setpoint in force is PX4's own target
    /// until PX4 follows; a departure from OFFBOARD is reported once.
    #[test]
    fn px4_offboard_is_asked_in_flight_with_the_held_throttle_and_its_loss_is_reported() {
        let p = CompanionParams {
            engage: true,
            engage_delay_s: 1.0,
            ..Config::default().companion
        };
        let mut o = Output::new(&p, OutputMode::Rates);
        for ms in (0..3000).step_by(4) {
            let s = o.step(&input(false, PX4_LOITER), at(ms));
            assert!(s.mode_request.is_none(), "asked on the ground at {ms} ms");
        }
        let mut asked = None;
        for ms in (3000..5000).step_by(4) {
            let s = o.step(&input(true, PX4_LOITER), at(ms));
            assert!((thrust(&s.setpoint).unwrap() - 0.7).abs() < 1e-6);
            if s.mode_request.is_some() {
                asked = Some(ms);
                break;
            }
            assert!(!o.following());
            assert_eq!(o.setpoint_in_force(), Vec3::new(0.0, 0.2, 0.0));
        }
        let asked = asked.expect("no OFFBOARD request");
        assert!((4000..4010).contains(&asked), "asked at {asked} ms");
        // Before the HEARTBEAT shows it, the request counts as followed.
        let s = o.step(&input(true, PX4_LOITER), at(asked + 4));
        assert!(o.following() && s.left_offboard.is_none());
        assert_eq!(o.setpoint_in_force(), Vec3::new(0.1, 0.0, 0.0));
        // In OFFBOARD PX4's VFR_HUD throttle echoes ours: the held one stays.
        let mut i = input(true, PX4_OFFBOARD);
        i.throttle_frac = Some(0.1);
        let s = o.step(&i, at(asked + 500));
        assert!((thrust(&s.setpoint).unwrap() - 0.7).abs() < 1e-6);
        // The failsafe switches to POSCTL: reported once, no new request, not followed.
        let pos = 3 << 16;
        let s = o.step(&input(true, pos), at(asked + 9000));
        assert_eq!(s.left_offboard, Some(pos));
        assert!(s.mode_request.is_none() && !o.following());
        let s = o.step(&input(true, pos), at(asked + 9004));
        assert_eq!(s.left_offboard, None);
    }

    #[test]
    fn other_autopilots_get_no_thrust_and_are_always_followed() {
        let p = Config::default().companion;
        let mut o = Output::new(&p, OutputMode::Rates);
        let mut i = input(true, 15);
        i.autopilot = Some((1, 1, AutopilotKind::ArduPilot));
        let s = o.step(&i, at(0));
        assert_eq!(thrust(&s.setpoint), None);
        assert!(o.following());
        assert_eq!(o.setpoint_in_force(), i.setpoint);
    }

    #[test]
    fn px4_attitude_target_back_in_offboard_means_px4_took_over() {
        let p = Config::default().companion;
        let mut o = Output::new(&p, OutputMode::Rates);
        let mut i = input(true, PX4_OFFBOARD);
        // In OFFBOARD with PX4's attitude target streaming: nothing (attitude offboard).
        assert!(!o.step(&i, at(0)).autopilot_took_over);
        assert!(!o.step(&i, at(4)).autopilot_took_over);
        // It goes quiet (rate offboard), then comes back: once.
        i.target_fresh = false;
        for ms in (8..2000).step_by(4) {
            assert!(!o.step(&i, at(ms)).autopilot_took_over);
        }
        i.target_fresh = true;
        assert!(o.step(&i, at(2000)).autopilot_took_over);
        assert!(!o.step(&i, at(2004)).autopilot_took_over);
        // Outside OFFBOARD the target is PX4's own: never a take-over.
        let mut o = Output::new(&p, OutputMode::Rates);
        let mut i = input(true, PX4_LOITER);
        i.target_fresh = false;
        o.step(&i, at(0));
        i.target_fresh = true;
        assert!(!o.step(&i, at(4)).autopilot_took_over);
    }
}
