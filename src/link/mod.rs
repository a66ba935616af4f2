//! MAVLink edge: the generated [`dialect`], byte [`frame`]s, [`transport`]s chosen by an
//! address string, the domain [`mapping`], the [`companion`] loop and the SITL's autopilot face.
pub mod companion;
pub mod dialect;
pub mod frame;
pub mod mapping;
pub mod run;
pub mod sitl_face;
pub mod transport;
