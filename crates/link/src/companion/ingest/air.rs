//! The autopilot's flight-phase, air-data and reference values as last received, with their
//! age on the autopilot's clock.
//!
//! Inputs ([`FlightData::observe`]): decoded HEARTBEAT (armed flag, system status, flight
//! mode), CURRENT_MODE (flight mode; the newer of it and HEARTBEAT's wins), EXTENDED_SYS_STATE, VFR_HUD, EKF_STATUS_REPORT, SCALED_PRESSURE, PID_TUNING,
//! NAV_CONTROLLER_OUTPUT and GLOBAL_POSITION_INT with their sender; ([`FlightData::on_sample`])
//! each admitted gyro sample's time (µs) and accelerometer (specific force, m/s², body FRD).
//! Outputs: the gate's [`PhaseIn`], the [`AirData`] accessor and the autopilot's own rate
//! references ([`FlightData::pid_desired`], [`FlightData::nav_attitude`]), each only from the
//! pinned autopilot (the caller names it).
//!
//! Contract: ages are measured on the autopilot's clock, by the gyro stream: a value is
//! stamped with the time of the last admitted gyro sample when it arrives (or of the first
//! one, if it came before any), so staleness does not depend on the wall clock (a lockstep
//! simulation or a replay runs at any speed). An autopilot reboot (the gyro clock going back
//! by more than 10 s) forgets every value. Air density is ρ = p / (R T) with R = 287.05
//! J/(kg·K) from SCALED_PRESSURE, else the ISA sea-level 1.225 kg/m³ ([`DensitySource`]).

use super::super::phase::{Fresh, PhaseIn};
use crate::mapping::Inbound;
use mavftc_sitl::Vec3;

/// Specific gas constant of dry air (J/(kg·K)).
pub const R_AIR_J_KG_K: f64 = 287.05;
/// ISA sea-level air density (kg/m³).
pub const ISA_SEA_LEVEL_KG_M3: f64 = 1.225;

/// Where [`AirData::density_kg_m3`] comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum DensitySource {
    /// ρ = p / (R T) from the autopilot's SCALED_PRESSURE.
    ScaledPressure,
    /// No SCALED_PRESSURE received: ISA sea level.
    IsaSeaLevel,
}

/// The latest air data, for the model (airspeed scheduling).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AirData {
    /// VFR_HUD airspeed (m/s); None if never received from the autopilot.
    pub airspeed_m_s: Option<f64>,
    /// Air density (kg/m³), see `density_source`.
    pub density_kg_m3: f64,
    pub density_source: DensitySource,
    /// Specific force (m/s², body FRD) of the latest gyro sample's accelerometer.
    pub specific_force_m_s2: Option<Vec3>,
    /// VFR_HUD throttle (0..1); None if never received from the autopilot.
    pub throttle_frac: Option<f64>,
    /// Autopilot time (s) of the latest admitted gyro sample (0 before any).
    pub time_s: f64,
}

/// A value with its sender and its stamp on the gyro clock (µs; None before any sample).
#[derive(Debug, Clone, Copy)]
struct Seen<T> {
    from: (u8, u8),
    at_us: Option<u64>,
    value: T,
}

/// The store of the latest values.
#[derive(Debug, Clone, Default)]
pub struct FlightData {
    clock_us: Option<u64>,
    /// HEARTBEAT (armed, MAV_STATE).
    armed: Option<Seen<(bool, u8)>>,
    /// The flight mode (`custom_mode`) of the latest HEARTBEAT or CURRENT_MODE.
    mode: Option<Seen<u32>>,
    landed: Option<Seen<u8>>,
    airspeed: Option<Seen<f64>>,
    throttle: Option<Seen<f64>>,
    ekf: Option<Seen<u16>>,
    pressure: Option<Seen<(f64, f64)>>,
    accel: Option<Seen<Vec3>>,
    pid: [Option<Seen<f64>>; 3],
    nav: Option<Seen<(f64, f64)>>,
    vz: Option<Seen<f64>>,
    /// GLOBAL_POSITION_INT's height above home (m).
    height: Option<Seen<f64>>,
}

/// Stamp `v` with the first sample time if it came before any.
fn fill<T>(v: &mut Option<Seen<T>>, t_us: u64) {
    if let Some(s) = v {
        s.at_us.get_or_insert(t_us);
    }
}

impl FlightData {
    fn seen<T>(&self, from: (u8, u8), value: T) -> Option<Seen<T>> {
        Some(Seen {
            from,
            at_us: self.clock_us,
            value,
        })
    }

    /// Keep a value from `from`; other messages are ignored.
    pub fn observe(&mut self, from: (u8, u8), msg: &Inbound) {
        match *msg {
            Inbound::Heartbeat {
                is_vehicle: true,
                armed,
                system_status,
                custom_mode,
                ..
            } => {
                self.armed = self.seen(from, (armed, system_status));
                self.mode = self.seen(from, custom_mode);
            }
            Inbound::CurrentMode { custom_mode } => self.mode = self.seen(from, custom_mode),
            Inbound::ExtendedSysState { landed_state } => {
                self.landed = self.seen(from, landed_state)
            }
            Inbound::VfrHud {
                airspeed_m_s,
                throttle_frac,
                ..
            } => {
                self.airspeed = self.seen(from, airspeed_m_s);
                self.throttle = self.seen(from, throttle_frac);
            }
            Inbound::EkfStatus { flags } => self.ekf = self.seen(from, flags),
            Inbound::Pressure {
                press_abs_pa,
                temperature_k,
                ..
            } => self.pressure = self.seen(from, (press_abs_pa, temperature_k)),
            Inbound::PidTuning {
                axis,
                desired_rad_s,
                ..
            } if axis < 3 => self.pid[axis] = self.seen(from, desired_rad_s),
            Inbound::NavController {
                roll_rad,
                pitch_rad,
            } => self.nav = self.seen(from, (roll_rad, pitch_rad)),
            Inbound::GlobalPosition {
                vz_m_s,
                relative_alt_m,
                ..
            } => {
                self.vz = self.seen(from, vz_m_s);
                self.height = self.seen(from, relative_alt_m);
            }
            _ => {}
        }
    }

    /// An admitted gyro sample of the autopilot `from` at `t_us` (µs), with its accelerometer.
    pub fn on_sample(&mut self, from: (u8, u8), t_us: u64, accel_m_s2: Option<Vec3>) {
        if matches!(self.clock_us, Some(c) if t_us.saturating_add(10_000_000) < c) {
            *self = Self::default();
        }
        self.clock_us = Some(t_us);
        fill(&mut self.armed, t_us);
        fill(&mut self.mode, t_us);
        fill(&mut self.landed, t_us);
        fill(&mut self.airspeed, t_us);
        fill(&mut self.throttle, t_us);
        fill(&mut self.ekf, t_us);
        fill(&mut self.pressure, t_us);
        fill(&mut self.nav, t_us);
        fill(&mut self.vz, t_us);
        fill(&mut self.height, t_us);
        for p in self.pid.iter_mut() {
            fill(p, t_us);
        }
        self.accel = accel_m_s2.and_then(|a| self.seen(from, a));
    }

    /// `v` if `ap` sent it, with its age (s) at the last sample.
    fn fresh<T: Copy>(&self, ap: (u8, u8), v: &Option<Seen<T>>) -> Option<Fresh<T>> {
        let s = v.as_ref().filter(|s| s.from == ap)?;
        let now = self.clock_us.unwrap_or(0);
        let age_s = now.saturating_sub(s.at_us.unwrap_or(now)) as f64 * 1e-6;
        Some(Fresh {
            value: s.value,
            age_s,
        })
    }

    /// The flight-phase gate's input, from the autopilot `ap`.
    pub fn phase_in(&self, ap: (u8, u8)) -> PhaseIn {
        PhaseIn {
            armed: self.fresh(ap, &self.armed).map(|f| Fresh {
                value: f.value.0,
                age_s: f.age_s,
            }),
            mode: self.fresh(ap, &self.mode).map(|f| f.value),
            height_m: self.fresh(ap, &self.height),
            landed_state: self.fresh(ap, &self.landed),
            airspeed_m_s: self.fresh(ap, &self.airspeed),
            ekf_flags: self.fresh(ap, &self.ekf),
        }
    }

    /// The latest air data from the autopilot `ap`.
    pub fn air_data(&self, ap: Option<(u8, u8)>) -> AirData {
        let ap = ap.unwrap_or((0, 0));
        let (density_kg_m3, density_source) = match self.fresh(ap, &self.pressure) {
            Some(Fresh {
                value: (p_pa, t_k), ..
            }) => (p_pa / (R_AIR_J_KG_K * t_k), DensitySource::ScaledPressure),
            None => (ISA_SEA_LEVEL_KG_M3, DensitySource::IsaSeaLevel),
        };
        AirData {
            airspeed_m_s: self.fresh(ap, &self.airspeed).map(|f| f.value),
            density_kg_m3,
            density_source,
            specific_force_m_s2: self.fresh(ap, &self.accel).map(|f| f.value),
            throttle_frac: self.fresh(ap, &self.throttle).map(|f| f.value),
            time_s: self.clock_us.unwrap_or(0) as f64 * 1e-6,
        }
    }

    /// PID_TUNING's desired rates (rad/s, FRD) of `ap` no older than `max_age_s`, per axis.
    pub fn pid_desired(&self, ap: (u8, u8), max_age_s: f64) -> [Option<f64>; 3] {
        self.pid.map(|p| {
            self.fresh(ap, &p)
                .filter(|f| f.age_s <= max_age_s)
                .map(|f| f.value)
        })
    }

    /// NAV_CONTROLLER_OUTPUT's demanded (roll, pitch) (rad) of `ap` no older than `max_age_s`.
    pub fn nav_attitude(&self, ap: (u8, u8), max_age_s: f64) -> Option<(f64, f64)> {
        self.fresh(ap, &self.nav)
            .filter(|f| f.age_s <= max_age_s)
            .map(|f| f.value)
    }

    /// GLOBAL_POSITION_INT's vertical speed (m/s, NED down) of `ap`.
    pub fn vz_m_s(&self, ap: (u8, u8)) -> Option<f64> {
        self.fresh(ap, &self.vz).map(|f| f.value)
    }
}

/// The flight data the other stages read, of the pinned autopilot only.
impl super::Ingest {
    /// The autopilot's ATTITUDE_TARGET rates (rad/s) if no further than `max_age_s` from the
    /// gyro sample at `sample_us` (µs).
    pub fn fresh_target(&self, sample_us: u64, max_age_s: f64) -> Option<Vec3> {
        self.own(self.autopilot_target)
            .filter(|t| super::age_us(sample_us, t.time_us) <= max_age_s * 1e6)
            .map(|t| t.value)
    }

    /// The pinned autopilot's (system, component), once pinned.
    pub(super) fn ap(&self) -> Option<(u8, u8)> {
        self.pin.pinned().map(|s| (s.sys, s.comp))
    }

    /// The flight-phase gate's input (all None before the pinning).
    pub fn phase_in(&self) -> PhaseIn {
        self.ap()
            .map(|ap| self.flight.phase_in(ap))
            .unwrap_or_default()
    }

    /// The latest air data of the autopilot (airspeed, density, specific force).
    pub fn air_data(&self) -> AirData {
        self.flight.air_data(self.ap())
    }

    /// PID_TUNING desired rates (rad/s, per FRD axis) no older than `max_age_s`.
    pub fn pid_desired(&self, max_age_s: f64) -> [Option<f64>; 3] {
        match self.ap() {
            Some(ap) => self.flight.pid_desired(ap, max_age_s),
            None => [None; 3],
        }
    }

    /// NAV_CONTROLLER_OUTPUT demanded (roll, pitch) (rad) no older than `max_age_s`.
    pub fn nav_attitude(&self, max_age_s: f64) -> Option<(f64, f64)> {
        self.flight.nav_attitude(self.ap()?, max_age_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ages_run_on_the_gyro_clock_and_density_falls_back_to_isa() {
        let ap = (1, 1);
        let mut f = FlightData::default();
        f.observe(
            ap,
            &Inbound::VfrHud {
                airspeed_m_s: 20.0,
                groundspeed_m_s: 0.0,
                climb_m_s: 0.0,
                throttle_frac: 0.0,
            },
        );
        f.on_sample(ap, 5_000_000, Some(Vec3::new(0.0, 0.0, -9.8)));
        let p = f.phase_in(ap);
        assert_eq!(
            p.airspeed_m_s.map(|a| (a.value, a.age_s)),
            Some((20.0, 0.0))
        );
        f.on_sample(ap, 7_500_000, None);
        assert_eq!(f.phase_in(ap).airspeed_m_s.map(|a| a.age_s), Some(2.5));
        // Another sender's values are not the autopilot's.
        assert!(f.phase_in((2, 1)).airspeed_m_s.is_none());
        let a = f.air_data(Some(ap));
        assert_eq!(a.density_source, DensitySource::IsaSeaLevel);
        assert_eq!(a.density_kg_m3, ISA_SEA_LEVEL_KG_M3);
        assert_eq!(a.specific_force_m_s2, None);
        f.observe(
            ap,
            &Inbound::Pressure {
                time_us: 0,
                press_abs_pa: 101_325.0,
                temperature_k: 288.15,
            },
        );
        let a = f.air_data(Some(ap));
        assert_eq!(a.density_source, DensitySource::ScaledPressure);
        assert!(
            (a.density_kg_m3 - 1.225).abs() < 1e-3,
            "{}",
            a.density_kg_m3
        );
        assert_eq!(a.time_s, 7.5);
        // A reboot (the clock back by more than 10 s) forgets everything.
        f.on_sample(ap, 30_000_000, None);
        assert!(f.phase_in(ap).airspeed_m_s.is_some());
        f.on_sample(ap, 1_000, None);
        assert!(f.phase_in(ap).airspeed_m_s.is_none());
    }

    #[test]
    fn the_mode_is_the_latest_of_heartbeat_and_current_mode() {
        let ap = (1, 1);
        let hb = |custom_mode| Inbound::Heartbeat {
            autopilot: crate::mapping::AutopilotKind::Px4,
            is_vehicle: true,
            custom_mode,
            armed: true,
            system_status: 4,
        };
        let mut f = FlightData::default();
        f.observe(ap, &hb(0x0304_0000));
        f.on_sample(ap, 1_000_000, None);
        assert_eq!(f.phase_in(ap).mode, Some(0x0304_0000));
        // PX4's CURRENT_MODE at the change, before the next 1 Hz HEARTBEAT.
        f.observe(
            ap,
            &Inbound::CurrentMode {
                custom_mode: 0x0504_0000,
            },
        );
        let p = f.phase_in(ap);
        assert_eq!(p.mode, Some(0x0504_0000));
        assert_eq!(p.armed.map(|a| a.value), Some(true), "the armed flag stays");
        f.observe(ap, &hb(0x0504_0000));
        assert_eq!(f.phase_in(ap).mode, Some(0x0504_0000));
        // A later HEARTBEAT with another mode is the newer word.
        f.observe(ap, &hb(0x0604_0000));
        assert_eq!(f.phase_in(ap).mode, Some(0x0604_0000));
        // Another sender's CURRENT_MODE is not the autopilot's mode.
        f.observe(
            (2, 1),
            &Inbound::CurrentMode {
                custom_mode: 0x0204_0000,
            },
        );
        assert_eq!(
            f.phase_in(ap).mode,
            None,
            "the latest mode came from another sender"
        );
    }
}
