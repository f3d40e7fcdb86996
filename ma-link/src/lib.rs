//! The MAVLink layer shared by `ma-agent` (a ground-station-like client) and `xcell-sim`
//! (an ArduPilot-like vehicle), so that both speak the ecosystem's conventions the same way:
//!
//! - `address`: connection strings in pymavlink/mavutil syntax (`tcp:HOST:PORT`,
//!   `tcpin:ADDR:PORT`, `udpin:`, `udpout:`, `serial:DEVICE:BAUD`), parsed once; each side
//!   says which roles it can take.
//! - `signing`: MAVLink 2 signing keys as MAVProxy and QGroundControl make them.
//! - `command_client`: the command protocol's sender (COMMAND_LONG resent with counted
//!   confirmations until our COMMAND_ACK; IN_PROGRESS waits), as a sync state machine.
//! - `message_id`: message ids by name, from the mavlink crate's definitions.
//! - `mission_client`: the mission download a ground station runs, as a sync state machine.
//! - `mission_server`: the vehicle's side of the mission protocol (uploads it drives with
//!   re-requests, downloads, missions, fences and rally points) as ArduPilot runs it.
//! - `peer`: link ids, senders and outgoing messages of a peer that serves several links.
//! - `mission_item`: mission items in both wire forms (MISSION_ITEM_INT and the deprecated
//!   float MISSION_ITEM), converted as ArduPilot converts them, and into the `missions`
//!   crate's `RawItem`.
//!
//! Nothing here is async: the transports (tokio) stay at each binary's edge.

pub mod address;
pub mod command_client;
pub mod message_id;
pub mod mission_client;
pub mod mission_item;
pub mod mission_server;
pub mod peer;
pub mod signing;
