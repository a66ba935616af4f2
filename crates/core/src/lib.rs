//! # mavftc-core — the numerical core of mavftc
//!
//! Owns: the airframe file and its types ([`airframe`]), the servo model ([`actuator`]),
//! attitude kinematics ([`kinematics`]), the control-oriented model `ẋ = A(x)x + B u + f`
//! ([`model`]), the fault observers ([`estimate`]), diagnosis and supervision ([`diagnose`]),
//! the robust FTC law ([`control`]), control allocation ([`allocate`]), shared reference
//! trajectories ([`reference`]) and the parameter specs of these ([`params`]).
//!
//! Contract: pure and deterministic. No I/O, no clock (time enters as `dt_s` or a timestamp
//! argument), no allocation in any `step`/`allocate` hot path, randomness only from RNGs the
//! caller seeds. Units SI; body axes FRD, navigation frame NED.
//!
//! May not import: tokio, MAVLink, the simulator (`mavftc-sitl`), the link or the arena.
//! Everything else in the workspace depends on this crate, never the reverse.

pub mod actuator;
pub mod airframe;
pub mod allocate;
pub mod build;
pub mod channel_map;
pub mod control;
pub mod diagnose;
pub mod estimate;
pub mod identify;
pub mod kinematics;
pub mod model;
pub mod noise;
pub mod params;
pub mod reference;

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
