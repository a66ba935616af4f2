//! Stage 4, the supervisor: the diagnosis and what is observable of the vehicle's authority
//! in, a supervisor transition (if any) out.
//!
//! Input: the [`Diagnosis`] in force, the surface deflections commanded by the autopilot
//! (rad) and the fraction of the previous rate setpoint removed by the ±`max_rate_rad_s`
//! clamp (0..1, from the control law), at the sample's [`Time`]. Output: the
//! [`Transition`] the [`Supervisor`] made at this sample, if any.
//!
//! The authority shortfall handed to the supervisor (0 = none, 1 = none of the demand
//! attained) is what can be seen beside an autopilot while a fault is declared:
//! - 1 while any surface not blamed for the fault is commanded within 2 % of its limit: the
//!   autopilot's healthy surfaces are pinned, so no moment is left to counter the fault (the
//!   supervisor's `degraded_hold_s` makes this "pinned persistently");
//! - otherwise the clamp fraction of the rate setpoint (the law asks for more than it may
//!   command; 0 in `monitor`).
//!
//! The shortfall of the allocation itself cannot be seen from here: the autopilot allocates,
//! and only its (already saturated) outputs are on the wire.

use super::{Stage, Time};
use mavftc_core::diagnose::params::DiagnosisParams;
use mavftc_core::diagnose::supervisor::{Supervisor, SupervisorState, Transition};
use mavftc_core::diagnose::{Diagnosis, Element};
use mavftc_sitl::{Airframe, SurfaceVec};

/// Input of [`SupervisorStage::step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupervisorIn {
    pub diag: Diagnosis,
    /// Commanded deflections (rad).
    pub u_cmd: SurfaceVec,
    /// Fraction of the previous rate setpoint removed by the clamp (0..1).
    pub rate_clamp_frac: f64,
}

/// The supervisor stage.
pub struct SupervisorStage {
    supervisor: Supervisor,
    /// Surface position limits (rad), airframe order.
    limits_rad: Vec<f64>,
}

impl SupervisorStage {
    pub fn new(airframe: &Airframe, diagnosis: &DiagnosisParams) -> Self {
        Self {
            supervisor: Supervisor::new(diagnosis),
            limits_rad: airframe.surfaces.iter().map(|s| s.limit_rad).collect(),
        }
    }

    pub fn state(&self) -> SupervisorState {
        self.supervisor.state()
    }

    /// Back to NOMINAL, forgetting any fault (the flight-phase gate closed: nothing is judged
    /// until it opens again).
    pub fn reset(&mut self) {
        self.supervisor.reset();
    }

    /// Authority shortfall (0..1) for the supervisor; see the module doc.
    fn authority_shortfall(&self, input: &SupervisorIn) -> f64 {
        if !input.diag.detected {
            return 0.0;
        }
        let blamed = match input.diag.element {
            Some(Element::Surface(i)) => Some(i),
            _ => None,
        };
        let pinned = self.limits_rad.iter().enumerate().any(|(i, &limit_rad)| {
            Some(i) != blamed && limit_rad > 0.0 && input.u_cmd[i].abs() >= 0.98 * limit_rad
        });
        if pinned {
            1.0
        } else {
            input.rate_clamp_frac
        }
    }
}

impl Stage for SupervisorStage {
    type In = SupervisorIn;
    type Out = Option<Transition>;

    fn step(&mut self, input: &SupervisorIn, t: Time) -> Option<Transition> {
        let shortfall = self.authority_shortfall(input);
        self.supervisor
            .step(t.sample_s(), &input.diag, shortfall, t.dt_s)
    }
}
