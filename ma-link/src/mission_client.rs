//! The mission protocol's download side (mavlink.io "Mission Protocol"), as a ground
//! station runs it: MISSION_REQUEST_LIST until a MISSION_COUNT, then MISSION_REQUEST_INT
//! for each item until it comes (either wire form), then MISSION_ACK. A synchronous state
//! machine: the caller sends what [`Download::request`] returns, waits up to its timeout
//! feeding every received message to [`Download::accept`], and asks again. No I/O here,
//! so the retries and the lossy cases are tested without sockets.

// MISSION_ITEM is deprecated but vehicles still answer with it.
#![allow(deprecated)]

use std::time::Duration;

use mavlink::dialects::ardupilotmega::*;

use crate::mission_item::{raw_item, raw_item_from_float};

/// Requests per step before the download is given up: more than the spec's 5 retries, so
/// that a link losing a third of its frames still transfers.
pub const TRIES: usize = 12;
/// The spec's timeouts: for the count, and per item.
pub const COUNT_TIMEOUT: Duration = Duration::from_millis(1500);
pub const ITEM_TIMEOUT: Duration = Duration::from_millis(250);

/// Why a download failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DownloadError {
    #[error("no MISSION_COUNT from the vehicle after {0} requests")]
    NoCount(usize),
    #[error("mission item {seq} never came ({tries} requests)")]
    NoItem { seq: u16, tries: usize },
}

/// A mission download in progress.
#[derive(Debug)]
pub struct Download {
    target_system: u8,
    target_component: u8,
    count: Option<u16>,
    items: Vec<missions::RawItem>,
    /// Requests sent for the current step.
    tries: usize,
}

impl Download {
    pub fn new(target_system: u8, target_component: u8) -> Download {
        Download {
            target_system,
            target_component,
            count: None,
            items: Vec::new(),
            tries: 0,
        }
    }

    /// Whether every item has come.
    pub fn done(&self) -> bool {
        self.count == Some(self.items.len() as u16)
    }

    /// The request to send now and how long to wait for its answer; an error once the
    /// current step has been asked [`TRIES`] times.
    pub fn request(&mut self) -> Result<(MavMessage, Duration), DownloadError> {
        self.tries += 1;
        let (target_system, target_component) = (self.target_system, self.target_component);
        let mission_type = MavMissionType::MAV_MISSION_TYPE_MISSION;
        match self.count {
            None if self.tries > TRIES => Err(DownloadError::NoCount(TRIES)),
            None => Ok((
                MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
                    target_system,
                    target_component,
                    mission_type,
                }),
                COUNT_TIMEOUT,
            )),
            Some(_) => {
                let seq = self.items.len() as u16;
                if self.tries > TRIES {
                    return Err(DownloadError::NoItem { seq, tries: TRIES });
                }
                Ok((
                    MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                        seq,
                        target_system,
                        target_component,
                        mission_type,
                    }),
                    ITEM_TIMEOUT,
                ))
            }
        }
    }

    /// Feeds a received message; true if it moved the download on (the count, or the
    /// item asked for). Anything else (a duplicate, another item, another mission type)
    /// is ignored.
    pub fn accept(&mut self, msg: &MavMessage) -> bool {
        let mission = MavMissionType::MAV_MISSION_TYPE_MISSION;
        let next = self.items.len() as u16;
        let item = match (self.count, msg) {
            (None, MavMessage::MISSION_COUNT(c)) if c.mission_type == mission => {
                self.count = Some(c.count);
                self.items.reserve(c.count as usize);
                self.tries = 0;
                return true;
            }
            (Some(_), MavMessage::MISSION_ITEM_INT(i)) if i.seq == next && !self.done() => {
                raw_item(i)
            }
            (Some(_), MavMessage::MISSION_ITEM(i)) if i.seq == next && !self.done() => {
                raw_item_from_float(i)
            }
            _ => return false,
        };
        self.items.push(item);
        self.tries = 0;
        true
    }

    /// The MISSION_ACK that ends a download.
    pub fn ack(&self) -> MavMessage {
        MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: self.target_system,
            target_component: self.target_component,
            mavtype: MavMissionResult::MAV_MISSION_ACCEPTED,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        })
    }

    /// The items (item 0, ArduPilot's home, included), once done.
    pub fn into_items(self) -> Option<Vec<missions::RawItem>> {
        self.done().then_some(self.items)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn item(seq: u16) -> MavMessage {
        MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
            seq,
            x: 1,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            ..Default::default()
        })
    }

    #[test]
    fn a_download_retries_each_step_and_ignores_what_it_did_not_ask_for() {
        let mut d = Download::new(1, 1);
        assert!(matches!(
            d.request(),
            Ok((MavMessage::MISSION_REQUEST_LIST(_), _))
        ));
        assert!(!d.accept(&item(0))); // no count yet
        let count = MISSION_COUNT_DATA {
            count: 2,
            ..Default::default()
        };
        assert!(d.accept(&MavMessage::MISSION_COUNT(count)));
        // The first item request is lost twice: asked again, same seq.
        for _ in 0..3 {
            let (m, wait) = d.request().unwrap();
            assert!(matches!(m, MavMessage::MISSION_REQUEST_INT(r) if r.seq == 0));
            assert_eq!(wait, ITEM_TIMEOUT);
        }
        assert!(!d.accept(&item(1)) && d.accept(&item(0)) && !d.accept(&item(0)));
        assert!(!d.done());
        let float = MavMessage::MISSION_ITEM(MISSION_ITEM_DATA {
            seq: 1,
            ..Default::default()
        });
        assert!(d.accept(&float) && d.done());
        assert_eq!(d.into_items().unwrap().len(), 2);
    }

    #[test]
    fn a_silent_vehicle_ends_the_download_with_the_step_that_failed() {
        let mut d = Download::new(1, 1);
        for _ in 0..TRIES {
            d.request().unwrap();
        }
        assert_eq!(d.request().unwrap_err(), DownloadError::NoCount(TRIES));
        let mut d = Download::new(1, 1);
        let count = MISSION_COUNT_DATA {
            count: 1,
            ..Default::default()
        };
        d.accept(&MavMessage::MISSION_COUNT(count));
        for _ in 0..TRIES {
            d.request().unwrap();
        }
        let e = d.request().unwrap_err().to_string();
        assert!(e.contains("mission item 0 never came"), "{e}");
    }
}
