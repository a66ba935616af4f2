//! MAVLink edge: the generated [`dialect`], byte [`frame`]s, [`transport`]s chosen by an
//! address string, the domain [`mapping`], the [`companion`] loop, the SITL's autopilot face and
//! the hot path's [`latency`] histogram.
pub mod companion;
pub mod dialect;
pub mod frame;
pub mod latency;
pub mod mapping;
pub mod run;
pub mod sitl_face;
pub mod transport;
