//! The guidance agent: a pure guidance core (`guidance`) driven by the table's policy, the
//! flight's safety rules as a sync state machine fed by events (`supervisor`), the
//! MAVLink edge (`link`, tokio) and the mission flight (`fly`) that connects them.

pub mod bench;
pub mod characterize;
pub mod flown;
pub mod fly;
pub mod frame;
pub mod guidance;
pub mod identity;
pub mod journal;
pub mod legs;
pub mod link;
pub mod pass_tables;
pub mod ready;
pub mod record;
pub mod shaping;
pub mod supervisor;
pub mod telemetry;
pub mod wpnav;
