//! # mavftc — fault-tolerance companion for MAVLink autopilots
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
//!
//! The numerical core ([`model`], [`estimate`], [`control`], [`allocate`], and the simulator
//! crate `mavftc_sitl`) is pure: no clocks, no I/O, no allocation per step. Time enters as
//! `dt_s`. The same step runs in the paper reproduction ([`reproduce`]), and at the
//! MAVLink edge.

pub mod allocate;
pub mod arena;
pub mod config;
pub mod control;
pub mod demo;
pub mod diagnose;
pub mod estimate;
pub mod link;
pub mod model;
pub mod plot;
pub mod reproduce;

pub use mavftc_sitl as sitl;
