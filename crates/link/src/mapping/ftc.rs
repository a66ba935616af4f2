//! The FTC_* messages of `dialect/mavftc.xml` from domain values, and the dialect's flag and
//! enum values for the companion's diagnosis.
//!
//! Inputs are SI (rad, rad/s, rad/s², µs since boot) in body FRD; they are narrowed to the
//! wire's `f32`. Integer codes (`state`, `output_mode`, flags) are the generated dialect
//! values; a code the dialect does not define is sent as the enum's first entry, and flag bits
//! it does not define are dropped.

use crate::dialect::{self as d, MavMessage};
use mavftc_core::diagnose::FaultClass;
use mavftc_sitl::Vec3;
use num_traits::FromPrimitive;

fn f3(v: &Vec3) -> [f32; 3] {
    [v[0] as f32, v[1] as f32, v[2] as f32]
}

/// Domain values of the FTC_* messages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FtcStatus {
    pub time_us: u64,
    pub fault_estimate_rad_s2: Vec3,
    pub residual_rad_s: Vec3,
    pub residual_norm: f64,
    pub residual_threshold: f64,
    pub fault_flags: u32,
    pub state: u8,
    pub output_mode: u8,
    pub blamed_element: i8,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorHealth {
    pub time_us: u64,
    pub effectiveness: [f64; 8],
    pub stuck_rad: [f64; 8],
    pub health_flags: [u8; 8],
    pub surface_count: u8,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorHealth {
    pub time_us: u64,
    pub gyro_bias_rad_s: Vec3,
    pub corrected_rates_rad_s: Vec3,
    pub flags: u16,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FtcControl {
    pub time_us: u64,
    pub reference_rates_rad_s: Vec3,
    pub setpoint_rates_rad_s: Vec3,
    pub fault_compensation_rad_s2: Vec3,
    pub robust_term_rad_s2: Vec3,
}

/// One injected fault as reported by the SITL's ground truth (codes of FTC_FAULT_UNIT,
/// FTC_FAULT_KIND and FTC_FAULT_PROFILE; onset in s of simulation time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthSlot {
    pub unit: u8,
    pub index: u8,
    pub kind: u8,
    pub profile: u8,
    pub onset_s: f64,
    pub magnitude: f64,
}

/// What the companion sends, as FTC_OUTPUT_MODE.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputModeCode {
    Monitor,
    Rates,
    Attitude,
    /// An output mode is configured but nothing is sent now (stale telemetry).
    Inhibited,
}

/// The FTC_OUTPUT_MODE value of `m`.
pub fn output_mode(m: OutputModeCode) -> u8 {
    (match m {
        OutputModeCode::Monitor => d::FtcOutputMode::FTC_OUTPUT_MODE_MONITOR,
        OutputModeCode::Rates => d::FtcOutputMode::FTC_OUTPUT_MODE_RATES,
        OutputModeCode::Attitude => d::FtcOutputMode::FTC_OUTPUT_MODE_ATTITUDE,
        OutputModeCode::Inhibited => d::FtcOutputMode::FTC_OUTPUT_MODE_INHIBITED,
    }) as u8
}

/// FTC_SURFACE_HEALTH flags of the surface blamed for a fault of class `class` (BLAMED |
/// SUSPECT and the class's bit; an additive or gyro class adds no bit).
pub fn blamed_surface_health(class: Option<FaultClass>) -> u8 {
    use d::FtcSurfaceHealth as H;
    let kind = match class {
        Some(FaultClass::Stuck) => H::FTC_SURFACE_HEALTH_STUCK,
        Some(FaultClass::HardOver) => H::FTC_SURFACE_HEALTH_HARDOVER,
        Some(FaultClass::Float) => H::FTC_SURFACE_HEALTH_FLOAT,
        Some(FaultClass::LossOfEffectiveness) => H::FTC_SURFACE_HEALTH_LOSS_OF_EFFECTIVENESS,
        _ => H::empty(),
    };
    (H::FTC_SURFACE_HEALTH_BLAMED | H::FTC_SURFACE_HEALTH_SUSPECT | kind).bits()
}

/// FTC_SENSOR_FLAGS: BIAS_P/Q/R for the blamed gyro axis (0 = p, 1 = q, 2 = r), STALE when
/// telemetry is stale.
pub fn sensor_flags(blamed_axis: Option<usize>, stale: bool) -> u16 {
    use d::FtcSensorFlags as S;
    let mut f = match blamed_axis {
        Some(0) => S::FTC_SENSOR_FLAGS_BIAS_P,
        Some(1) => S::FTC_SENSOR_FLAGS_BIAS_Q,
        Some(2) => S::FTC_SENSOR_FLAGS_BIAS_R,
        _ => S::empty(),
    };
    if stale {
        f |= S::FTC_SENSOR_FLAGS_STALE;
    }
    f.bits()
}

pub fn ftc_status(s: &FtcStatus) -> MavMessage {
    MavMessage::FTC_STATUS(d::FTC_STATUS_DATA {
        time_usec: s.time_us,
        fault_estimate: f3(&s.fault_estimate_rad_s2),
        residual: f3(&s.residual_rad_s),
        residual_norm: s.residual_norm as f32,
        residual_threshold: s.residual_threshold as f32,
        fault_flags: d::FtcFaultFlags::from_bits_truncate(s.fault_flags),
        state: d::FtcSupervisorState::from_u8(s.state)
            .unwrap_or(d::FtcSupervisorState::FTC_SUPERVISOR_STATE_NOMINAL),
        output_mode: d::FtcOutputMode::from_u8(s.output_mode)
            .unwrap_or(d::FtcOutputMode::FTC_OUTPUT_MODE_MONITOR),
        blamed_element: s.blamed_element,
    })
}

pub fn actuator_health(a: &ActuatorHealth) -> MavMessage {
    MavMessage::FTC_ACTUATOR_HEALTH(d::FTC_ACTUATOR_HEALTH_DATA {
        time_usec: a.time_us,
        effectiveness: a.effectiveness.map(|x| x as f32),
        stuck_position: a.stuck_rad.map(|x| x as f32),
        health_flags: a.health_flags,
        surface_count: a.surface_count,
    })
}

pub fn sensor_health(s: &SensorHealth) -> MavMessage {
    MavMessage::FTC_SENSOR_HEALTH(d::FTC_SENSOR_HEALTH_DATA {
        time_usec: s.time_us,
        gyro_bias: f3(&s.gyro_bias_rad_s),
        corrected_rates: f3(&s.corrected_rates_rad_s),
        flags: d::FtcSensorFlags::from_bits_truncate(s.flags),
    })
}

pub fn ftc_control(c: &FtcControl) -> MavMessage {
    MavMessage::FTC_CONTROL(d::FTC_CONTROL_DATA {
        time_usec: c.time_us,
        reference_rates: f3(&c.reference_rates_rad_s),
        setpoint_rates: f3(&c.setpoint_rates_rad_s),
        fault_compensation: f3(&c.fault_compensation_rad_s2),
        robust_term: f3(&c.robust_term_rad_s2),
    })
}

/// FTC_FAULT_TRUTH of the first 4 slots at `time_us` (simulation time).
pub fn fault_truth(time_us: u64, slots: &[TruthSlot]) -> MavMessage {
    let mut m = d::FTC_FAULT_TRUTH_DATA {
        time_usec: time_us,
        fault_count: slots.len().min(4) as u8,
        ..Default::default()
    };
    for (i, s) in slots.iter().take(4).enumerate() {
        m.unit[i] = s.unit;
        m.index[i] = s.index;
        m.kind[i] = s.kind;
        m.profile[i] = s.profile;
        m.onset_s[i] = s.onset_s as f32;
        m.magnitude[i] = s.magnitude as f32;
    }
    MavMessage::FTC_FAULT_TRUTH(m)
}
