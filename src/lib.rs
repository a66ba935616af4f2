//! # mavftc — fault-tolerance companion for MAVLink autopilots
//!
//! This crate is the `mavftc` command line (`src/main.rs`, `src/cli.rs`: parse → validate →
//! run). Its library is a facade that re-exports the workspace's crates under one name, so
//! tests, benches and users write `mavftc::model` rather than the crate that owns it:
//!
//! | crate | owns | may not import |
//! |---|---|---|
//! | `mavftc-core` | airframe, servo model, kinematics, model, estimate, diagnose, control, allocate, params | tokio, MAVLink, sitl, link, arena |
//! | `mavftc-sitl` (`sitl/`) | plant physics, faults, profiles, disturbance, simulated vehicle | tokio, MAVLink, link, arena |
//! | `mavftc-link` | dialect, framing, transports, mapping, companion pipeline, runners, SITL MAVLink face, parameter file | arena |
//! | `mavftc-arena` | arena suites/flights/metrics/reports, paper reproduction, demo, plots | — |
//!
//! Data flow of one step (all in SI units, body FRD axes, NED for navigation):
//!
//! ```text
//! telemetry (gyro y, surface positions u, autopilot targets, timestamps)
//!   → estimate   FaultEstimator::step(&Sample, dt) -> Estimate { x̂, f̂, residual }
//!   → control    Controller::step(&Reference, &y, &Estimate, dt, unattained) -> ControlTerms { v }
//!   → allocate   Allocator::allocate(v, &B, &bounds) -> surface commands
//!   → link       messages out (FTC_*, STATUSTEXT, NAMED_VALUE_FLOAT, SET_ATTITUDE_TARGET)
//! ```

pub use mavftc_arena::{demo, plot, reproduce};
pub use mavftc_core::{actuator, airframe, allocate, control, diagnose, estimate, kinematics};
pub use mavftc_core::{identify, model, noise, params, reference};
pub use mavftc_link as link;
pub use mavftc_link::config;
pub use mavftc_sitl as sitl;

/// The arena (benchmark of diagnosis methods): `mavftc_arena`'s root module.
pub mod arena {
    pub use mavftc_arena::*;
}
