//! X-Cell 60 helicopter simulator: the Gavrilets model (HB: V. Gavrilets, "Dynamic Model for
//! a Miniature Aerobatic Helicopter", Handbook of UAVs, Springer 2015, ch. 15), its trim and
//! linearisation, the paper's velocity control system, disturbances and sensors, and an
//! ArduPilot-Copter-like MAVLink vehicle around them.
//!
//! Frames (one convention for the crate): NED inertial, body FRD, heading clockwise from
//! north. Nothing here is async except the `link` module (the I/O edge).

pub mod airframe;
pub mod app;
pub mod autopilot;
pub mod bench;
pub mod characterize;
pub mod disturbance;
pub mod link;
pub mod model;
pub mod params;
pub mod rotor;
pub mod sensors;
pub mod servo;
pub mod sim;
pub mod trim;
pub mod vehicle;
