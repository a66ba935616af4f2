//! Stage 6, the rate reference: the latest gyro, attitude and autopilot target in, the
//! [`Reference`] (rates rad/s and their derivative rad/s², FRD) out.
//!
//! - `monitor`: the autopilot's own demand, with a zero derivative, from the first source
//!   that is fresh (no older than [`REFERENCE_MAX_AGE_S`] on the autopilot clock):
//!   1. ATTITUDE_TARGET's body rates (PX4, ArduCopter);
//!   2. PID_TUNING's desired rates (ArduPilot, one message per axis: an axis without a fresh
//!      one takes the gyro's);
//!   3. NAV_CONTROLLER_OUTPUT's demanded roll φ_d and pitch θ_d, by the first-order law
//!      p_r = `hold_gain_1_s` (φ_d − φ), q_r = `hold_gain_1_s` (θ_d − θ) (φ, θ the latest
//!      attitude; the yaw rate is the gyro's, the message demands no yaw);
//!   4. the gyro itself.
//!
//!   The source in use is [`ReferenceStage::source`]. Nothing waits for any of them.
//! - `rates`/`attitude`, `companion.reference = "script"`: seed 000 §5's profile scaled by
//!   `reference_scale`, its time counted from engagement (or from the autopilot's boot with
//!   `reference_from_boot`).
//! - `rates`/`attitude`, `"hold"`: `hold_gain_1_s` × the attitude error (axis-angle, each
//!   component wrapped to ±π) to the attitude measured at engagement, re-taken whenever the
//!   autopilot changes its flight mode (HEARTBEAT / CURRENT_MODE `custom_mode`: entering GUIDED or OFFBOARD
//!   hands over the attitude flown then) and at every sample while the autopilot does not
//!   follow the companion (`ReferenceIn::following`: PX4 outside OFFBOARD); zero until both
//!   are known. Unless `hold_heading`, only the bank and pitch are held and the yaw follows a
//!   coordinated turn at the current bank (a fixed wing cannot hold a heading while banked):
//!   the reference adds the turn's body rates for ψ̇ = g·tan φ / V at the VFR_HUD airspeed.
//!
//! Engagement is the first admitted sample in `rates`/`attitude` mode: its sample time and
//! the attitude then are kept ([`ReferenceStage::engaged_at_us`]).

use super::{OutputMode, Stage, Time};
use crate::config::{CompanionParams, ReferenceSource};
use mavftc_core::control::Reference;
use mavftc_sitl::kinematics::{quat_from_euler, wrap_pi};
use mavftc_sitl::Vec3;
use nalgebra::UnitQuaternion;

/// Input of [`ReferenceStage::step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceIn {
    /// Measured rates (rad/s).
    pub y: Vec3,
    /// Latest attitude (Euler ZYX, rad).
    pub attitude: Option<Vec3>,
    /// Autopilot rate target (ATTITUDE_TARGET, rad/s), if fresh.
    pub autopilot_target: Option<Vec3>,
    /// PID_TUNING desired rates (rad/s) per FRD axis, those fresh.
    pub pid_desired: [Option<f64>; 3],
    /// NAV_CONTROLLER_OUTPUT demanded (roll, pitch) (rad), if fresh.
    pub nav_attitude: Option<(f64, f64)>,
    /// Whether the autopilot is the built-in SITL (`reference = "auto"` scripts only there).
    pub builtin_sitl: bool,
    /// The autopilot's flight mode (HEARTBEAT / CURRENT_MODE `custom_mode`): a change re-takes the hold.
    pub autopilot_mode: Option<u32>,
    /// The autopilot flies the companion's setpoints (`Output::following`): while it does
    /// not, the hold attitude is re-taken at every sample (the reference tracks the aircraft).
    pub following: bool,
    /// The autopilot's airspeed (VFR_HUD, m/s), for the hold's coordinated turn.
    pub airspeed_m_s: Option<f64>,
}

/// Oldest autopilot demand used as the monitor reference (s, autopilot clock).
pub const REFERENCE_MAX_AGE_S: f64 = 1.0;

/// Where the monitor-mode reference came from at the last sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MonitorSource {
    AttitudeTarget,
    PidTuning,
    NavController,
    Gyro,
    /// Not in monitor mode (the scripted or hold reference).
    Own,
}

impl MonitorSource {
    pub fn name(self) -> &'static str {
        match self {
            MonitorSource::AttitudeTarget => "ATTITUDE_TARGET rates",
            MonitorSource::PidTuning => "PID_TUNING desired rates",
            MonitorSource::NavController => "NAV_CONTROLLER_OUTPUT attitude (first-order law)",
            MonitorSource::Gyro => "gyro (no autopilot demand)",
            MonitorSource::Own => "companion's own",
        }
    }
}

/// The reference stage.
pub struct ReferenceStage {
    p: CompanionParams,
    mode: OutputMode,
    engaged_at_us: Option<u64>,
    hold_attitude: Option<UnitQuaternion<f64>>,
    source: MonitorSource,
    autopilot_mode: super::phase::ModeWatch,
}

impl ReferenceStage {
    pub fn new(p: &CompanionParams, mode: OutputMode) -> Self {
        Self {
            p: p.clone(),
            mode,
            engaged_at_us: None,
            hold_attitude: None,
            autopilot_mode: Default::default(),
            source: if mode == OutputMode::Monitor {
                MonitorSource::Gyro
            } else {
                MonitorSource::Own
            },
        }
    }

    /// Sample time (µs) of engagement, once engaged.
    pub fn engaged_at_us(&self) -> Option<u64> {
        self.engaged_at_us
    }

    /// The source of the last reference.
    pub fn source(&self) -> MonitorSource {
        self.source
    }

    /// The monitor-mode reference rates (rad/s) and their source (see the module doc).
    fn monitor(&self, i: &ReferenceIn) -> (Vec3, MonitorSource) {
        if let Some(r) = i.autopilot_target {
            return (r, MonitorSource::AttitudeTarget);
        }
        if i.pid_desired.iter().any(Option::is_some) {
            let r = Vec3::from_fn(|k, _| i.pid_desired[k].unwrap_or(i.y[k]));
            return (r, MonitorSource::PidTuning);
        }
        if let (Some((roll_d, pitch_d)), Some(att)) = (i.nav_attitude, i.attitude) {
            let k = self.p.hold_gain_1_s;
            let r = Vec3::new(
                k * wrap_pi(roll_d - att[0]),
                k * wrap_pi(pitch_d - att[1]),
                i.y[2],
            );
            return (r, MonitorSource::NavController);
        }
        (i.y, MonitorSource::Gyro)
    }

    fn script(&self, time_us: u64) -> Reference {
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

    fn hold(&self, attitude: Option<Vec3>, airspeed_m_s: Option<f64>) -> Reference {
        let (Some(hold), Some(e)) = (self.hold_attitude, attitude) else {
            return Reference::default();
        };
        let target = if self.p.hold_heading {
            hold
        } else {
            let (roll, pitch, _) = hold.euler_angles();
            quat_from_euler(&Vec3::new(roll, pitch, e[2]))
        };
        let err = quat_from_euler(&e).inverse() * target;
        let v = err.scaled_axis();
        let v = Vec3::new(wrap_pi(v[0]), wrap_pi(v[1]), wrap_pi(v[2]));
        let turn = if self.p.hold_heading {
            Vec3::zeros()
        } else {
            coordinated_turn_rates(e, airspeed_m_s)
        };
        Reference {
            rates_rad_s: v * self.p.hold_gain_1_s + turn,
            rates_dot_rad_s2: Vec3::zeros(),
        }
    }
}

/// Standard gravity (m/s²).
const G_M_S2: f64 = 9.80665;
/// Bank (rad) beyond which the coordinated-turn rate is not extrapolated (60°).
const TURN_MAX_BANK_RAD: f64 = std::f64::consts::FRAC_PI_3;
/// Lowest airspeed (m/s) the coordinated-turn rate is computed at.
const TURN_MIN_AIRSPEED_M_S: f64 = 5.0;

/// Body rates (rad/s, FRD) of a coordinated level turn at the attitude `e` (Euler ZYX): heading
/// rate ψ̇ = g·tan φ / V, body rates (−ψ̇ sin θ, ψ̇ sin φ cos θ, ψ̇ cos φ cos θ); zero without an
/// airspeed or below `TURN_MIN_AIRSPEED_M_S`.
fn coordinated_turn_rates(e: Vec3, airspeed_m_s: Option<f64>) -> Vec3 {
    let Some(v) = airspeed_m_s.filter(|v| v.is_finite() && *v >= TURN_MIN_AIRSPEED_M_S) else {
        return Vec3::zeros();
    };
    let (roll, pitch) = (e[0].clamp(-TURN_MAX_BANK_RAD, TURN_MAX_BANK_RAD), e[1]);
    let psi_dot = G_M_S2 * roll.tan() / v;
    Vec3::new(
        -psi_dot * pitch.sin(),
        psi_dot * roll.sin() * pitch.cos(),
        psi_dot * roll.cos() * pitch.cos(),
    )
}

impl Stage for ReferenceStage {
    type In = ReferenceIn;
    type Out = Reference;

    fn step(&mut self, input: &ReferenceIn, t: Time) -> Reference {
        let engaged = self.mode != OutputMode::Monitor;
        if engaged && self.engaged_at_us.is_none() {
            self.engaged_at_us = Some(t.sample_us);
            self.hold_attitude = input.attitude.map(|a| quat_from_euler(&a));
        }
        // A new flight mode (e.g. GUIDED, when the autopilot starts to follow): hold the
        // attitude it hands over, not the one of engagement (at boot: the parked aircraft's).
        let changed = self.autopilot_mode.changed(input.autopilot_mode);
        if engaged && (changed || !input.following) {
            if let Some(a) = input.attitude {
                self.hold_attitude = Some(quat_from_euler(&a));
            }
        }
        if self.mode == OutputMode::Monitor {
            let (rates_rad_s, source) = self.monitor(input);
            self.source = source;
            return Reference {
                rates_rad_s,
                rates_dot_rad_s2: Vec3::zeros(),
            };
        }
        match self.p.reference {
            ReferenceSource::Script => self.script(t.sample_us),
            ReferenceSource::Auto if input.builtin_sitl => self.script(t.sample_us),
            ReferenceSource::Hold | ReferenceSource::Auto => {
                self.hold(input.attitude, input.airspeed_m_s)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    /// Level, no reference source, no mode, the autopilot followed (tests override what they
    /// are about).
    fn input() -> ReferenceIn {
        ReferenceIn {
            y: Vec3::zeros(),
            attitude: Some(Vec3::zeros()),
            autopilot_target: None,
            pid_desired: [None; 3],
            nav_attitude: None,
            builtin_sitl: false,
            autopilot_mode: None,
            following: true,
            airspeed_m_s: None,
        }
    }

    fn t() -> Time {
        Time {
            now_s: 0.0,
            sample_us: 1_000,
            dt_s: 0.004,
        }
    }

    #[test]
    fn the_monitor_reference_takes_the_first_fresh_autopilot_demand() {
        let p = Config::default().companion;
        let mut r = ReferenceStage::new(&p, OutputMode::Monitor);
        let y = Vec3::new(0.1, 0.2, 0.3);
        let mut i = ReferenceIn {
            y,
            attitude: Some(Vec3::new(0.1, 0.0, 0.0)),
            builtin_sitl: true,
            ..input()
        };
        assert_eq!(r.step(&i, t()).rates_rad_s, y);
        assert_eq!(r.source(), MonitorSource::Gyro);
        i.nav_attitude = Some((0.3, -0.1));
        let k = p.hold_gain_1_s;
        let out = r.step(&i, t()).rates_rad_s;
        assert!(
            (out - Vec3::new(k * 0.2, -k * 0.1, 0.3)).norm() < 1e-12,
            "{out}"
        );
        assert_eq!(r.source(), MonitorSource::NavController);
        i.pid_desired = [Some(-0.5), None, Some(0.05)];
        assert_eq!(r.step(&i, t()).rates_rad_s, Vec3::new(-0.5, 0.2, 0.05));
        assert_eq!(r.source(), MonitorSource::PidTuning);
        i.autopilot_target = Some(Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(r.step(&i, t()).rates_rad_s, Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(r.source(), MonitorSource::AttitudeTarget);
    }

    #[test]
    fn the_hold_is_retaken_when_the_autopilot_changes_mode() {
        let p = CompanionParams {
            reference: ReferenceSource::Hold,
            ..Config::default().companion
        };
        let mut r = ReferenceStage::new(&p, OutputMode::Attitude);
        let mut i = ReferenceIn {
            autopilot_mode: Some(12),
            ..input()
        };
        r.step(&i, t());
        // Banked 0.3 rad in the same mode: the hold (level) asks to roll back.
        i.attitude = Some(Vec3::new(0.3, 0.0, 0.0));
        assert!(r.step(&i, t()).rates_rad_s[0] < -0.1);
        // The mode changes (GUIDED): the attitude handed over is held.
        i.autopilot_mode = Some(15);
        assert!(r.step(&i, t()).rates_rad_s.norm() < 1e-9);
    }

    #[test]
    fn the_hold_tracks_the_aircraft_while_the_autopilot_does_not_follow() {
        let p = CompanionParams {
            reference: ReferenceSource::Hold,
            ..Config::default().companion
        };
        let mut r = ReferenceStage::new(&p, OutputMode::Rates);
        let mut i = ReferenceIn {
            autopilot_mode: Some(4 << 16 | 3 << 24), // PX4 AUTO.LOITER
            following: false,
            ..input()
        };
        r.step(&i, t());
        // PX4 circles in its loiter: the reference stays at rest (no wound-up error).
        for k in 1..50 {
            i.attitude = Some(Vec3::new(0.3, 0.05, 0.02 * k as f64));
            assert!(r.step(&i, t()).rates_rad_s.norm() < 1e-9);
        }
        // OFFBOARD (the companion is followed): the attitude of the switch is held.
        i.following = true;
        assert!(r.step(&i, t()).rates_rad_s.norm() < 1e-9);
        i.attitude = Some(Vec3::new(0.6, 0.05, 1.5));
        assert!(r.step(&i, t()).rates_rad_s[0] < -0.1);
    }

    #[test]
    fn a_fixed_wing_hold_flies_a_coordinated_turn_at_the_held_bank() {
        let (bank, v) = (0.3_f64, 15.0);
        let r = coordinated_turn_rates(Vec3::new(bank, 0.0, 1.0), Some(v));
        let psi_dot = 9.80665 * bank.tan() / v;
        assert!((r - Vec3::new(0.0, psi_dot * bank.sin(), psi_dot * bank.cos())).norm() < 1e-12);
        assert_eq!(
            coordinated_turn_rates(Vec3::new(bank, 0.0, 0.0), None),
            Vec3::zeros()
        );
        let p = CompanionParams {
            reference: ReferenceSource::Hold,
            ..Config::default().companion
        };
        let mut st = ReferenceStage::new(&p, OutputMode::Rates);
        let mut i = ReferenceIn {
            attitude: Some(Vec3::new(bank, 0.05, 0.0)),
            autopilot_mode: Some(6 << 16),
            airspeed_m_s: Some(v),
            ..input()
        };
        st.step(&i, t());
        // The heading has turned on: no yaw error, only the turn's rates.
        i.attitude = Some(Vec3::new(bank, 0.05, 0.8));
        let out = st.step(&i, t()).rates_rad_s;
        let want = coordinated_turn_rates(Vec3::new(bank, 0.05, 0.8), Some(v));
        assert!((out - want).norm() < 1e-9, "{out} vs {want}");
    }
}
