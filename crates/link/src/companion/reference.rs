//! Stage 6, the rate reference: the latest gyro, attitude and autopilot target in, the
//! [`Reference`] (rates rad/s and their derivative rad/s², FRD) out.
//!
//! - `monitor`: the autopilot's own ATTITUDE_TARGET rates (the gyro until one came), with a
//!   zero derivative.
//! - `rates`/`attitude`, `companion.reference = "script"`: seed 000 §5's profile scaled by
//!   `reference_scale`, its time counted from engagement (or from the autopilot's boot with
//!   `reference_from_boot`).
//! - `rates`/`attitude`, `"hold"`: `hold_gain_1_s` × the attitude error (axis-angle, each
//!   component wrapped to ±π) to the attitude measured at engagement; zero until both are
//!   known.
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
    /// Latest autopilot rate target (rad/s).
    pub autopilot_target: Option<Vec3>,
}

/// The reference stage.
pub struct ReferenceStage {
    p: CompanionParams,
    mode: OutputMode,
    engaged_at_us: Option<u64>,
    hold_attitude: Option<UnitQuaternion<f64>>,
}

impl ReferenceStage {
    pub fn new(p: &CompanionParams, mode: OutputMode) -> Self {
        Self {
            p: p.clone(),
            mode,
            engaged_at_us: None,
            hold_attitude: None,
        }
    }

    /// Sample time (µs) of engagement, once engaged.
    pub fn engaged_at_us(&self) -> Option<u64> {
        self.engaged_at_us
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

    fn hold(&self, attitude: Option<Vec3>) -> Reference {
        let (Some(hold), Some(e)) = (self.hold_attitude, attitude) else {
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

impl Stage for ReferenceStage {
    type In = ReferenceIn;
    type Out = Reference;

    fn step(&mut self, input: &ReferenceIn, t: Time) -> Reference {
        let engaged = self.mode != OutputMode::Monitor;
        if engaged && self.engaged_at_us.is_none() {
            self.engaged_at_us = Some(t.sample_us);
            self.hold_attitude = input.attitude.map(|a| quat_from_euler(&a));
        }
        if self.mode == OutputMode::Monitor {
            return Reference {
                rates_rad_s: input.autopilot_target.unwrap_or(input.y),
                rates_dot_rad_s2: Vec3::zeros(),
            };
        }
        match self.p.reference {
            ReferenceSource::Script => self.script(t.sample_us),
            ReferenceSource::Hold => self.hold(input.attitude),
        }
    }
}
