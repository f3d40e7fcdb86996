//! The evaluation of the guidance, in-process and in simulated time (no sockets): the
//! agent's guidance core (`agent::guidance`) drives the simulator's velocity control
//! system on the simulated estimate, so hundreds of flights take seconds.
//!
//! - `scenarios`: the paper's experiment (planned, open-loop and closed-loop flights of
//!   the paper's example and its variants, the paper's findings as paired tests), and
//!   `--mavlink`, a sample flown again over the real MAVLink path by `ma-agent fly`;
//! - `missions`: random multi-waypoint missions flown with every policy;
//! - `stats`: the paired tests and intervals both use.
//!
//! Run as `ma-eval` or `ma-agent eval` (which runs the `ma-eval` beside it).

pub mod missions;
pub mod scenarios;
pub mod stats;
