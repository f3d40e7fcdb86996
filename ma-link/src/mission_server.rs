//! The vehicle's side of the MAVLink mission protocol as ArduPilot implements it
//! (`MissionItemProtocol.cpp`), for missions, fences and rally points (mavlink.md section 4),
//! as a sync state machine: `xcell-sim` runs it, and any other vehicle or test peer can.
//!
//! - Mission item 0 is home: downloads return the current home there, uploads must carry a
//!   placeholder item 0 (its content is not used).
//! - Uploads are driven by the vehicle: it requests each item with MISSION_REQUEST (40) like
//!   ArduPilot (or MISSION_REQUEST_INT with `request_int`), accepts MISSION_ITEM_INT and
//!   MISSION_ITEM, re-requests every second and gives up after 8 s with
//!   OPERATION_CANCELLED. A wrong sequence number gets INVALID_SEQUENCE and the transfer
//!   goes on; a bad item ends it with the matching error; a second uploader, or a download
//!   during an upload, gets DENIED. The new list replaces the old one only when complete.

// ArduPilot still speaks the deprecated parts of MAVLink (MISSION_REQUEST, MISSION_ITEM,
// SET_MODE, the *_INT global frames, BODY_OFFSET_NED), so a faithful vehicle uses them.
#![allow(deprecated)]

use crate::mission_item::{frame_is_global, item_from_float, item_to_float};
use crate::peer::{LinkId, Outgoing, Peer};
use mavlink::dialects::ardupilotmega::*;

/// Items a list can hold (ArduPilot's SITL mission storage holds 700+).
pub const CAPACITY: usize = 700;
/// Re-request interval and upload timeout, s (ArduPilot: 1000 ms and 8000 ms).
pub const REREQUEST_S: f64 = 1.0;
pub const UPLOAD_TIMEOUT_S: f64 = 8.0;

/// One of the three lists.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ListKind {
    Mission,
    Fence,
    Rally,
}

impl ListKind {
    fn of(t: MavMissionType) -> Option<Self> {
        match t {
            MavMissionType::MAV_MISSION_TYPE_MISSION => Some(Self::Mission),
            MavMissionType::MAV_MISSION_TYPE_FENCE => Some(Self::Fence),
            MavMissionType::MAV_MISSION_TYPE_RALLY => Some(Self::Rally),
            _ => None,
        }
    }
    fn wire(self) -> MavMissionType {
        match self {
            Self::Mission => MavMissionType::MAV_MISSION_TYPE_MISSION,
            Self::Fence => MavMissionType::MAV_MISSION_TYPE_FENCE,
            Self::Rally => MavMissionType::MAV_MISSION_TYPE_RALLY,
        }
    }
    fn index(self) -> usize {
        self as usize
    }
}

#[derive(Clone, Debug)]
struct Upload {
    kind: ListKind,
    peer: Peer,
    count: u16,
    next: u16,
    items: Vec<MISSION_ITEM_INT_DATA>,
    last_request_s: f64,
    last_progress_s: f64,
}

/// Stored lists and the transfer in progress.
#[derive(Clone, Debug, Default)]
pub struct Missions {
    lists: [Vec<MISSION_ITEM_INT_DATA>; 3],
    upload: Option<Upload>,
    /// Current mission item (1 after an upload, like ArduPilot).
    pub current: u16,
    /// Request items with MISSION_REQUEST_INT instead of ArduPilot's MISSION_REQUEST.
    pub request_int: bool,
    /// Bumped on every change of the mission (reported as MISSION_CURRENT.mission_id).
    pub mission_id: u32,
    /// Per DO_JUMP item, the times its jump was taken (`AP_Mission`'s jump tracking):
    /// cleared with the mission and when item 0 is set current.
    jumps_taken: std::collections::BTreeMap<u16, u16>,
}

/// MAV_CMD_NAV_LAST: commands numbered up to it are navigation commands
/// (`AP_Mission::is_nav_cmd`).
const NAV_LAST: u32 = 95;

fn ack(peer: Peer, kind: MavMissionType, result: MavMissionResult) -> Outgoing {
    Outgoing::to(
        peer.link,
        MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: peer.system,
            target_component: peer.component,
            mavtype: result,
            mission_type: kind,
            opaque_id: 0,
        }),
    )
}

/// Whether a command is accepted in a list, and whether it carries a location.
fn command_class(kind: ListKind, cmd: MavCmd) -> Option<bool> {
    use MavCmd::*;
    match kind {
        ListKind::Mission => match cmd {
            MAV_CMD_NAV_WAYPOINT
            | MAV_CMD_NAV_LOITER_UNLIM
            | MAV_CMD_NAV_LOITER_TURNS
            | MAV_CMD_NAV_LOITER_TIME
            | MAV_CMD_NAV_LAND
            | MAV_CMD_NAV_TAKEOFF
            | MAV_CMD_NAV_SPLINE_WAYPOINT
            | MAV_CMD_NAV_LOITER_TO_ALT
            | MAV_CMD_DO_SET_HOME
            | MAV_CMD_DO_SET_ROI
            | MAV_CMD_DO_SET_ROI_LOCATION => Some(true),
            MAV_CMD_NAV_RETURN_TO_LAUNCH
            | MAV_CMD_NAV_DELAY
            | MAV_CMD_NAV_GUIDED_ENABLE
            | MAV_CMD_CONDITION_DELAY
            | MAV_CMD_CONDITION_DISTANCE
            | MAV_CMD_CONDITION_YAW
            | MAV_CMD_DO_JUMP
            | MAV_CMD_DO_CHANGE_SPEED
            | MAV_CMD_DO_SET_SERVO
            | MAV_CMD_DO_SET_RELAY
            | MAV_CMD_DO_REPEAT_SERVO
            | MAV_CMD_DO_REPEAT_RELAY
            | MAV_CMD_DO_DIGICAM_CONTROL
            | MAV_CMD_DO_SET_CAM_TRIGG_DIST
            | MAV_CMD_DO_MOUNT_CONTROL
            | MAV_CMD_DO_GRIPPER
            | MAV_CMD_DO_AUX_FUNCTION
            | MAV_CMD_DO_SET_ROI_NONE
            | MAV_CMD_DO_FENCE_ENABLE => Some(false),
            _ => None,
        },
        ListKind::Fence => match cmd {
            MAV_CMD_NAV_FENCE_RETURN_POINT
            | MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
            | MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
            | MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
            | MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION => Some(true),
            _ => None,
        },
        ListKind::Rally => match cmd {
            MAV_CMD_NAV_RALLY_POINT => Some(true),
            _ => None,
        },
    }
}

/// ArduPilot's item checks (AP_Mission::mavlink_int_to_mission_cmd), in its order.
fn validate(
    kind: ListKind,
    item: &MISSION_ITEM_INT_DATA,
    seq_is_home: bool,
) -> Result<(), MavMissionResult> {
    if seq_is_home {
        return Ok(()); // the home placeholder is not used
    }
    let Some(has_location) = command_class(kind, item.command) else {
        return Err(MavMissionResult::MAV_MISSION_UNSUPPORTED);
    };
    let frame_ok =
        frame_is_global(item.frame) || (!has_location && item.frame == MavFrame::MAV_FRAME_MISSION);
    if !frame_ok {
        return Err(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME);
    }
    let params = [item.param1, item.param2, item.param3, item.param4];
    if let Some(i) = params.iter().position(|p| p.is_infinite()) {
        return Err([
            MavMissionResult::MAV_MISSION_INVALID_PARAM1,
            MavMissionResult::MAV_MISSION_INVALID_PARAM2,
            MavMissionResult::MAV_MISSION_INVALID_PARAM3,
            MavMissionResult::MAV_MISSION_INVALID_PARAM4,
        ][i]);
    }
    if has_location && frame_is_global(item.frame) {
        // Lat/lon of 0/0 means "here" for land and takeoff; anything else must be on Earth.
        if item.x.unsigned_abs() > 900_000_000 {
            return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM5_X);
        }
        if item.y.unsigned_abs() > 1_800_000_000 {
            return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM6_Y);
        }
        if !item.z.is_finite() || item.z.abs() > 100_000.0 {
            return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM7);
        }
    }
    Ok(())
}

/// Where home is, for item 0 of the mission.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HomeItem {
    pub lat_e7: i32,
    pub lon_e7: i32,
    pub alt_amsl_m: f32,
}

impl Missions {
    /// Items of the mission list, item 0 (home) included.
    pub fn mission(&self, home: HomeItem) -> Vec<MISSION_ITEM_INT_DATA> {
        (0..self.count(ListKind::Mission) as u16)
            .map(|s| self.item(ListKind::Mission, s, home))
            .collect()
    }

    fn count(&self, kind: ListKind) -> usize {
        match kind {
            // Home is always there.
            ListKind::Mission => self.lists[0].len().max(1),
            k => self.lists[k.index()].len(),
        }
    }

    fn item(&self, kind: ListKind, seq: u16, home: HomeItem) -> MISSION_ITEM_INT_DATA {
        if kind == ListKind::Mission && seq == 0 {
            return MISSION_ITEM_INT_DATA {
                seq: 0,
                command: MavCmd::MAV_CMD_NAV_WAYPOINT,
                frame: MavFrame::MAV_FRAME_GLOBAL,
                x: home.lat_e7,
                y: home.lon_e7,
                z: home.alt_amsl_m,
                autocontinue: 1,
                mission_type: kind.wire(),
                ..Default::default()
            };
        }
        let mut it = self.lists[kind.index()][seq as usize].clone();
        it.seq = seq;
        it.current = u8::from(kind == ListKind::Mission && seq == self.current);
        it.mission_type = kind.wire();
        it
    }

    fn request(&self, up: &Upload) -> Outgoing {
        let (system, component) = (up.peer.system, up.peer.component);
        let msg = if self.request_int {
            MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq: up.next,
                target_system: system,
                target_component: component,
                mission_type: up.kind.wire(),
            })
        } else {
            MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
                seq: up.next,
                target_system: system,
                target_component: component,
                mission_type: up.kind.wire(),
            })
        };
        Outgoing::to(up.peer.link, msg)
    }

    /// Is an upload in progress (for STATUSTEXT and tests)?
    pub fn uploading(&self) -> bool {
        self.upload.is_some()
    }

    /// Handle a mission-protocol message; returns the replies (empty if not ours).
    pub fn handle(
        &mut self,
        peer: Peer,
        msg: &MavMessage,
        now_s: f64,
        home: HomeItem,
    ) -> Vec<Outgoing> {
        let mut out = Vec::new();
        match msg {
            MavMessage::MISSION_COUNT(m) => {
                let Some(kind) = ListKind::of(m.mission_type) else {
                    out.push(ack(
                        peer,
                        m.mission_type,
                        MavMissionResult::MAV_MISSION_UNSUPPORTED,
                    ));
                    return out;
                };
                if let Some(up) = &self.upload {
                    if !up.peer.same_sender(&peer) {
                        out.push(ack(
                            peer,
                            m.mission_type,
                            MavMissionResult::MAV_MISSION_DENIED,
                        ));
                        return out;
                    }
                }
                self.upload = None;
                if m.count == 0 {
                    self.lists[kind.index()].clear();
                    self.current = 0;
                    self.mission_id = self.mission_id.wrapping_add(1);
                    self.jumps_taken.clear();
                    out.push(ack(
                        peer,
                        m.mission_type,
                        MavMissionResult::MAV_MISSION_ACCEPTED,
                    ));
                    return out;
                }
                if m.count as usize > CAPACITY {
                    out.push(ack(
                        peer,
                        m.mission_type,
                        MavMissionResult::MAV_MISSION_NO_SPACE,
                    ));
                    return out;
                }
                let up = Upload {
                    kind,
                    peer,
                    count: m.count,
                    next: 0,
                    items: Vec::with_capacity(m.count as usize),
                    last_request_s: now_s,
                    last_progress_s: now_s,
                };
                out.push(self.request(&up));
                self.upload = Some(up);
            }
            MavMessage::MISSION_ITEM_INT(it) => {
                self.receive_item(peer, it.clone(), now_s, &mut out)
            }
            MavMessage::MISSION_ITEM(it) => {
                self.receive_item(peer, item_from_float(it), now_s, &mut out)
            }
            MavMessage::MISSION_REQUEST_LIST(m) => {
                let Some(kind) = ListKind::of(m.mission_type) else {
                    out.push(ack(
                        peer,
                        m.mission_type,
                        MavMissionResult::MAV_MISSION_UNSUPPORTED,
                    ));
                    return out;
                };
                if self.upload.is_some() {
                    out.push(ack(
                        peer,
                        m.mission_type,
                        MavMissionResult::MAV_MISSION_DENIED,
                    ));
                    return out;
                }
                out.push(Outgoing::to(
                    peer.link,
                    MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                        count: self.count(kind) as u16,
                        target_system: peer.system,
                        target_component: peer.component,
                        mission_type: m.mission_type,
                        opaque_id: 0,
                    }),
                ));
            }
            MavMessage::MISSION_REQUEST_INT(m) => {
                self.download_item(peer, m.seq, m.mission_type, true, home, &mut out)
            }

            MavMessage::MISSION_REQUEST(m) => {
                self.download_item(peer, m.seq, m.mission_type, false, home, &mut out)
            }
            MavMessage::MISSION_CLEAR_ALL(m) => {
                let kinds: Vec<ListKind> = if m.mission_type == MavMissionType::MAV_MISSION_TYPE_ALL
                {
                    vec![ListKind::Mission, ListKind::Fence, ListKind::Rally]
                } else if let Some(k) = ListKind::of(m.mission_type) {
                    vec![k]
                } else {
                    out.push(ack(
                        peer,
                        m.mission_type,
                        MavMissionResult::MAV_MISSION_UNSUPPORTED,
                    ));
                    return out;
                };
                if self.upload.is_some() {
                    out.push(ack(
                        peer,
                        m.mission_type,
                        MavMissionResult::MAV_MISSION_DENIED,
                    ));
                    return out;
                }
                for k in kinds {
                    self.lists[k.index()].clear();
                    if k == ListKind::Mission {
                        self.current = 0;
                        self.mission_id = self.mission_id.wrapping_add(1);
                        self.jumps_taken.clear();
                    }
                }
                out.push(ack(
                    peer,
                    m.mission_type,
                    MavMissionResult::MAV_MISSION_ACCEPTED,
                ));
            }

            // ArduPilot answers on the requesting link with exactly the seq asked for (some
            // ground stations take it as the acknowledgement), even where it holds another
            // (for a DO command, the navigation item after it); the periodic
            // MISSION_CURRENT ([`Self::mission_current`]) reports the item it holds.
            MavMessage::MISSION_SET_CURRENT(m) if self.set_current(m.seq) => {
                out.push(Outgoing::to(peer.link, self.mission_current_as(m.seq)));
            }
            _ => {}
        }
        out
    }

    /// MISSION_CURRENT as the vehicle reports it: the current item, the count without home,
    /// the mission's id; the mission is never running (no AUTO).
    pub fn mission_current(&self) -> MavMessage {
        self.mission_current_as(self.current)
    }

    /// [`Self::mission_current`] with `seq` in place of the current item.
    fn mission_current_as(&self, seq: u16) -> MavMessage {
        let count = self.mission_count();
        MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
            seq,
            total: count.saturating_sub(1),
            mission_state: if count <= 1 {
                MissionState::MISSION_STATE_NO_MISSION
            } else {
                MissionState::MISSION_STATE_NOT_STARTED
            },
            mission_mode: 0,
            mission_id: self.mission_id,
            fence_id: 0,
            rally_points_id: 0,
        })
    }

    /// Set the current item as `AP_Mission::set_current_cmd` does for a mission that is not
    /// running (this vehicle flies no AUTO): the current item becomes the first navigation
    /// item from `seq` on, passing over DO commands and taking a DO_JUMP while its repeats
    /// last (`get_next_cmd`, which counts the jump); item 0 restarts the jump counts and
    /// means item 1. False, and nothing changed, if `seq` is out of range or no navigation
    /// item follows (ArduPilot only says so in STATUSTEXT).
    pub fn set_current(&mut self, seq: u16) -> bool {
        let items = &self.lists[ListKind::Mission.index()];
        if (seq as usize) >= self.count(ListKind::Mission) || items.len() <= 1 {
            return false;
        }
        let mut taken = match seq {
            0 => Default::default(),
            _ => self.jumps_taken.clone(),
        };
        let mut k = seq.max(1) as usize;
        // A mission of DO_JUMPs to each other, repeating for ever, has no navigation item:
        // bounded as ArduPilot bounds its search.
        for _ in 0..items.len() * 4 + 64 {
            let Some(it) = items.get(k) else {
                return false;
            };
            if it.command == MavCmd::MAV_CMD_DO_JUMP {
                let (target, repeat) = (it.param1 as usize, it.param2 as i32);
                let n = taken.entry(k as u16).or_insert(0);
                if repeat < 0 || i32::from(*n) < repeat {
                    *n = n.saturating_add(1);
                    k = target.max(1);
                } else {
                    k += 1;
                }
            } else if (it.command as u32) <= NAV_LAST {
                self.current = k as u16;
                self.jumps_taken = taken;
                return true;
            } else {
                k += 1;
            }
        }
        false
    }

    /// Number of mission items, home included.
    pub fn mission_count(&self) -> u16 {
        self.count(ListKind::Mission) as u16
    }

    fn download_item(
        &self,
        peer: Peer,
        seq: u16,
        mtype: MavMissionType,
        int: bool,
        home: HomeItem,
        out: &mut Vec<Outgoing>,
    ) {
        let Some(kind) = ListKind::of(mtype) else {
            out.push(ack(peer, mtype, MavMissionResult::MAV_MISSION_UNSUPPORTED));
            return;
        };
        if self.upload.is_some() {
            out.push(ack(peer, mtype, MavMissionResult::MAV_MISSION_DENIED));
            return;
        }
        if seq as usize >= self.count(kind) {
            out.push(ack(
                peer,
                mtype,
                MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
            ));
            return;
        }
        let mut it = self.item(kind, seq, home);
        it.target_system = peer.system;
        it.target_component = peer.component;
        let msg = if int {
            MavMessage::MISSION_ITEM_INT(it)
        } else {
            MavMessage::MISSION_ITEM(item_to_float(&it))
        };
        out.push(Outgoing::to(peer.link, msg));
    }

    fn receive_item(
        &mut self,
        peer: Peer,
        it: MISSION_ITEM_INT_DATA,
        now_s: f64,
        out: &mut Vec<Outgoing>,
    ) {
        let Some(up) = self.upload.as_mut() else {
            return; // no transfer in progress: ArduPilot ignores stray items
        };
        if !up.peer.same_sender(&peer) {
            out.push(ack(
                peer,
                it.mission_type,
                MavMissionResult::MAV_MISSION_DENIED,
            ));
            return;
        }
        if ListKind::of(it.mission_type) != Some(up.kind) {
            out.push(ack(
                peer,
                it.mission_type,
                MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
            ));
            return;
        }
        if it.seq != up.next {
            out.push(ack(
                peer,
                it.mission_type,
                MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
            ));
            return;
        }
        let home_slot = up.kind == ListKind::Mission && it.seq == 0;
        if let Err(code) = validate(up.kind, &it, home_slot) {
            out.push(ack(peer, it.mission_type, code));
            self.upload = None;
            return;
        }
        let mut it = it;
        // ArduPilot stores the location's altitude frame and reports it with the plain
        // (non-_INT) frame numbers, which MAVLink now defines as synonyms.
        it.frame = match it.frame {
            MavFrame::MAV_FRAME_GLOBAL_INT => MavFrame::MAV_FRAME_GLOBAL,
            MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT => MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
            MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT_INT => MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT,
            f => f,
        };
        up.items.push(it);
        up.next += 1;
        up.last_progress_s = now_s;
        up.last_request_s = now_s;
        if up.next == up.count {
            let up = self.upload.take().expect("upload in progress");
            self.lists[up.kind.index()] = up.items;
            if up.kind == ListKind::Mission {
                self.current = if up.count > 1 { 1 } else { 0 };
                self.mission_id = self.mission_id.wrapping_add(1);
                self.jumps_taken.clear();
            }
            out.push(ack(
                peer,
                up.kind.wire(),
                MavMissionResult::MAV_MISSION_ACCEPTED,
            ));
        } else {
            let req = self.request(self.upload.as_ref().expect("upload in progress"));
            out.push(req);
        }
    }

    /// Timers: re-request the awaited item every second, cancel after 8 s of silence.
    pub fn tick(&mut self, now_s: f64) -> Vec<Outgoing> {
        let mut out = Vec::new();
        let Some(up) = self.upload.as_mut() else {
            return out;
        };
        if now_s - up.last_progress_s >= UPLOAD_TIMEOUT_S {
            let peer = up.peer;
            let kind = up.kind;
            self.upload = None;
            out.push(ack(
                peer,
                kind.wire(),
                MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
            ));
        } else if now_s - up.last_request_s >= REREQUEST_S {
            up.last_request_s = now_s;
            let req = self.request(self.upload.as_ref().expect("upload in progress"));
            out.push(req);
        }
        out
    }

    /// The link an upload talks to, if any (so a closed link can cancel it).
    pub fn upload_link(&self) -> Option<LinkId> {
        self.upload.as_ref().map(|u| u.peer.link)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn item(seq: u16, command: MavCmd, p1: f32, p2: f32) -> MISSION_ITEM_INT_DATA {
        MISSION_ITEM_INT_DATA {
            seq,
            command,
            param1: p1,
            param2: p2,
            ..Default::default()
        }
    }

    #[test]
    fn setting_a_do_item_current_holds_the_navigation_item_after_it_taking_jumps_as_ardupilot() {
        use MavCmd::*;
        let mut m = Missions::default();
        // 1, 2 waypoints; 3 DO_JUMP to 1 once; 4 DO_CHANGE_SPEED; 5 a waypoint.
        m.lists[0] = vec![
            item(0, MAV_CMD_NAV_WAYPOINT, 0.0, 0.0),
            item(1, MAV_CMD_NAV_WAYPOINT, 0.0, 0.0),
            item(2, MAV_CMD_NAV_WAYPOINT, 0.0, 0.0),
            item(3, MAV_CMD_DO_JUMP, 1.0, 1.0),
            item(4, MAV_CMD_DO_CHANGE_SPEED, 1.0, 3.0),
            item(5, MAV_CMD_NAV_WAYPOINT, 0.0, 0.0),
        ];
        assert!(m.set_current(2));
        assert_eq!(m.current, 2, "a navigation item is held as it is");
        assert!(m.set_current(3));
        assert_eq!(m.current, 1, "the jump, taken once");
        assert!(m.set_current(3));
        assert_eq!(
            m.current, 5,
            "its repeat used: on after it, past the DO command"
        );
        assert!(m.set_current(4));
        assert_eq!(m.current, 5);
        assert!(m.set_current(0));
        assert_eq!(m.current, 1, "item 0 means 1, and restarts the counts");
        assert!(m.set_current(3));
        assert_eq!(m.current, 1);
        assert!(!m.set_current(6), "out of range");
        assert_eq!(m.current, 1, "unchanged");
        // A jump that repeats for ever is always taken.
        m.lists[0][3].param2 = -1.0;
        for _ in 0..3 {
            assert!(m.set_current(3));
            assert_eq!(m.current, 1);
        }
        // Only DO commands after it: refused, nothing changed.
        m.lists[0].truncate(5);
        assert!(!m.set_current(4));
        assert_eq!(m.current, 1);
        // Over the protocol: the requesting link alone is answered, with the seq asked for.
        let peer = Peer {
            link: 7,
            system: 255,
            component: 190,
        };
        let set = MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
            seq: 3,
            target_system: 1,
            target_component: 1,
        });
        let home = HomeItem {
            lat_e7: 0,
            lon_e7: 0,
            alt_amsl_m: 0.0,
        };
        let out = m.handle(peer, &set, 0.0, home);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].link, Some(7));
        assert!(matches!(&out[0].msg, MavMessage::MISSION_CURRENT(c) if c.seq == 3));
        assert!(matches!(m.mission_current(), MavMessage::MISSION_CURRENT(c) if c.seq == 1));
    }
}
