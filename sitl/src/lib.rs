//! # mavftc-sitl — pure simulator physics for mavftc
//!
//! Everything here is deterministic, allocation-free per step, and knows nothing of clocks,
//! sockets or MAVLink. Time is passed in as `dt_s`; randomness comes only from seeded RNGs.
//!
//! Inputs: surface commands (rad, positive by the airframe's sign convention), step `dt_s` (s).
//! Outputs: true body rates `x = [p, q, r]` (rad/s, body FRD), attitude (unit quaternion
//! body→NED, Euler ZYX angles in rad), actual surface positions (rad), and the gyro
//! measurement (rad/s) after sensor faults and noise.
//!
//! Modules:
//! - [`airframe`]: the airframe file (TOML): inertia, geometry, flight condition, aerodynamic
//!   derivatives, surfaces with limits and servo calibration; validated at load.
//! - [`plant`]: the attitude dynamics of seed 000 eq. 3-5 and its RK4 integration.
//! - [`kinematics`]: Euler-angle kinematics (seed 000 eq. 2) and quaternion propagation.
//! - [`actuator`]: per-surface position limit, rate limit and first-order lag.
//! - [`fault`]: surface, gyro and additive faults with onset times and time profiles.
//! - [`profile`]: fault time profiles of seed 001 (step, pulse, oscillatory, ...).
//! - [`disturbance`]: seeded band-limited bounded disturbance `‖r‖ ≤ σ` and gyro noise.
//! - [`sim`]: the whole simulated vehicle: plant + actuators + faults + disturbance + sensor.

pub mod actuator;
pub mod airframe;
pub mod disturbance;
pub mod fault;
pub mod kinematics;
pub mod plant;
pub mod profile;
pub mod sim;

pub use airframe::{Airframe, AirframeError};

/// Largest number of control surfaces any airframe may declare (the FTC_* messages carry 8).
pub const MAX_SURFACES: usize = 8;

/// One value per surface (rad unless stated); slots past the airframe's surface count are 0.
pub type SurfaceVec = nalgebra::SVector<f64, MAX_SURFACES>;
/// Body-frame 3-vector (FRD), units given where used.
pub type Vec3 = nalgebra::Vector3<f64>;
/// 3×3 matrix.
pub type Mat3 = nalgebra::Matrix3<f64>;
/// Control effectiveness: angular acceleration (rad/s², body FRD) per rad of each surface.
pub type Effectiveness = nalgebra::SMatrix<f64, 3, MAX_SURFACES>;
