//! Who a message came from and where one goes, for a peer that serves several links (a
//! vehicle with ground stations on TCP and UDP): the link id its transport gave the
//! connection, and the sender's MAVLink system and component ids.

use mavlink::dialects::ardupilotmega::MavMessage;

/// A connection to a ground station or agent (TCP client or UDP peer).
pub type LinkId = u32;

/// Who sent a message: the link it came on and its MAVLink ids.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Peer {
    pub link: LinkId,
    pub system: u8,
    pub component: u8,
}

impl Peer {
    /// ArduPilot tells uploaders apart by system and component id.
    pub fn same_sender(&self, other: &Peer) -> bool {
        self.system == other.system && self.component == other.component
    }
}

/// A message to send: to one link, or to all of them.
#[derive(Clone, Debug, PartialEq)]
pub struct Outgoing {
    pub link: Option<LinkId>,
    pub msg: MavMessage,
}

impl Outgoing {
    pub fn to(link: LinkId, msg: MavMessage) -> Self {
        Self {
            link: Some(link),
            msg,
        }
    }
    pub fn all(msg: MavMessage) -> Self {
        Self { link: None, msg }
    }
}
