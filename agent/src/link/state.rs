//! What the link knows of the vehicle: the reader task folds every received message into
//! a [`VehicleState`], and the rest of the agent reads it through typed accessors in SI
//! units and domain types (the estimate in NED / body FRD, see `guidance::Estimate`;
//! home as a `missions::GeoPoint`). The raw MAVLink structs stay in here.

use std::collections::VecDeque;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::*;
use mavlink::MavHeader;
use tokio::sync::watch;

use crate::guidance::Estimate;
use crate::telemetry::{self, Clock, Rejected};

/// ArduCopter mode numbers used here.
pub const MODE_GUIDED: u32 = 4;
/// Parameters kept in the state at most.
pub const MAX_PARAMS: usize = 64;
/// COMMAND_ACKs kept for a command in flight, at most.
pub const MAX_PENDING_ACKS: usize = 32;
/// Mission-protocol messages kept for a download at most (a ground station's traffic on a
/// long flight must not grow the state without bound).
const MISSION_BACKLOG: usize = 64;
/// STATUSTEXTs kept, the newest (a chatty vehicle on a long flight must not grow the state).
const TEXT_BACKLOG: usize = 256;
/// MISSION_CURRENT changes kept for the control loop, which reads them once a step.
pub const CURRENT_CHANGES: usize = 8;

/// What we know of the vehicle, updated by the reader task. Fields are the link's; the
/// agent reads them with the methods below.
#[derive(Clone, Debug, Default)]
pub struct VehicleState {
    pub(super) system: u8,
    heartbeat: Option<HEARTBEAT_DATA>,
    heartbeat_at: Option<Instant>,
    attitude: Option<ATTITUDE_DATA>,
    local: Option<LOCAL_POSITION_NED_DATA>,
    global: Option<GLOBAL_POSITION_INT_DATA>,
    home: Option<HOME_POSITION_DATA>,
    landed: Option<MavLandedState>,
    sys_status: Option<SYS_STATUS_DATA>,
    /// The last MISSION_CURRENT's seq, with when it came.
    mission_current: Option<(Instant, u16)>,
    /// The MISSION_CURRENT seqs as they changed, oldest first (the newest
    /// [`CURRENT_CHANGES`]), and how many changes came in all: the newest kept is number
    /// `total - 1`. ArduPilot answers a ground station's DO_JUMP set current with the jump's
    /// seq and broadcasts the jump's target at once: two changes within one control step,
    /// which the last report alone would lose.
    current_changes: VecDeque<u16>,
    current_changes_total: u64,
    /// COMMAND_ACKs not yet read by a command in flight, oldest first (at most
    /// [`MAX_PENDING_ACKS`]).
    pub(super) acks: Vec<COMMAND_ACK_DATA>,
    /// The newest STATUSTEXTs (at most [`TEXT_BACKLOG`]) and how many came in all.
    texts: VecDeque<String>,
    texts_seen: usize,
    /// Mission-protocol messages addressed to us, oldest first.
    pub(super) mission: Vec<MavMessage>,
    /// The state clock's check (`telemetry::Clock`) and the samples dropped as bad.
    clock: Clock,
    rejected: Rejected,
    /// The vehicle's AUTOPILOT_VERSION, once asked for (`identity`).
    autopilot_version: Option<AUTOPILOT_VERSION_DATA>,
    /// PARAM_VALUEs heard, by name (bounded: the names `identity` asks for, and any the
    /// vehicle broadcasts, at most [`MAX_PARAMS`]).
    params: std::collections::BTreeMap<String, f32>,
}

/// Which of the streams a flight needs have been heard (`ready::wait_ready`).
#[derive(Clone, Copy, Debug)]
pub struct Streams {
    pub local: bool,
    pub attitude: bool,
    pub global: bool,
    pub landed: bool,
    pub sys_status: bool,
}

impl VehicleState {
    /// The estimate from the last checked LOCAL_POSITION_NED and ATTITUDE: NED position
    /// and heading, body-frame velocity (heading frame) and the yaw rate about the vertical.
    pub fn estimate(&self) -> Option<Estimate> {
        let (l, a) = (self.local.as_ref()?, self.attitude.as_ref()?);
        let yaw = a.yaw as f64;
        let (u_m_s, v_m_s) =
            automaton::frame::heading_frame_from_ned(yaw, l.vx as f64, l.vy as f64);
        let (roll, pitch) = (a.roll as f64, a.pitch as f64);
        let r = (a.pitchspeed as f64 * roll.sin() + a.yawspeed as f64 * roll.cos()) / pitch.cos();
        Some(Estimate {
            t_s: l.time_boot_ms as f64 / 1000.0,
            north_m: l.x as f64,
            east_m: l.y as f64,
            alt_m: -l.z as f64,
            heading_rad: yaw,
            u_m_s,
            v_m_s,
            r_rad_s: r,
        })
    }

    /// The last checked LOCAL_POSITION_NED alone (no attitude needed): (t s, north m,
    /// east m, altitude m up).
    pub fn position(&self) -> Option<(f64, f64, f64, f64)> {
        self.local.as_ref().map(|l| {
            (
                l.time_boot_ms as f64 / 1000.0,
                l.x as f64,
                l.y as f64,
                -l.z as f64,
            )
        })
    }

    /// The vehicle's boot clock at the last checked LOCAL_POSITION_NED (ms).
    pub fn time_boot_ms(&self) -> Option<u32> {
        self.local.as_ref().map(|l| l.time_boot_ms)
    }

    /// Altitude above the local origin (m, up), from LOCAL_POSITION_NED.
    pub fn local_alt_m(&self) -> Option<f64> {
        self.local.as_ref().map(|l| -l.z as f64)
    }

    /// Home as HOME_POSITION gives it (lat, lon deg; altitude AMSL m).
    pub fn home(&self) -> Option<missions::GeoPoint> {
        self.home.as_ref().map(|h| missions::GeoPoint {
            lat_deg: h.latitude as f64 / 1e7,
            lon_deg: h.longitude as f64 / 1e7,
            alt_amsl_m: h.altitude as f64 / 1000.0,
        })
    }

    /// Home's position in the local NED frame (m; zero where not given): the EKF's origin
    /// is not home (ArduPilot sets home again at arming).
    pub fn home_local_ned_m(&self) -> (f64, f64, f64) {
        let finite = |v: f32| if v.is_finite() { v as f64 } else { 0.0 };
        self.home
            .as_ref()
            .map_or((0.0, 0.0, 0.0), |h| (finite(h.x), finite(h.y), finite(h.z)))
    }

    pub fn streams(&self) -> Streams {
        Streams {
            local: self.local.is_some(),
            attitude: self.attitude.is_some(),
            global: self.global.is_some(),
            landed: self.landed.is_some(),
            sys_status: self.sys_status.is_some(),
        }
    }

    /// The pre-arm checks as SYS_STATUS reports them (MAV_SYS_STATUS_PREARM_CHECK): None
    /// when the vehicle does not report the bit (then only an arming attempt tells).
    pub fn prearm_ok(&self) -> Option<bool> {
        let st = self.sys_status.as_ref()?;
        let bit = MavSysStatusSensor::from_bits_truncate(0x1000_0000);
        st.onboard_control_sensors_present
            .contains(bit)
            .then(|| st.onboard_control_sensors_health.contains(bit))
    }

    /// How many STATUSTEXTs have come so far: a mark for [`VehicleState::last_text_since`].
    pub fn text_mark(&self) -> usize {
        self.texts_seen
    }

    /// The vehicle's last STATUSTEXT that starts with one of `prefixes` (e.g. ArduPilot's
    /// "PreArm" and "Arm" reasons).
    pub fn last_text(&self, prefixes: &[&str]) -> Option<&str> {
        self.last_text_since(0, prefixes)
    }

    /// [`VehicleState::last_text`] among the texts that came after `mark`
    /// ([`VehicleState::text_mark`] when the caller acted): a reason given since, not a
    /// stale one.
    pub fn last_text_since(&self, mark: usize, prefixes: &[&str]) -> Option<&str> {
        let first_kept = self.texts_seen - self.texts.len();
        self.texts
            .iter()
            .skip(mark.saturating_sub(first_kept))
            .rev()
            .find(|t| prefixes.iter().any(|p| t.starts_with(p)))
            .map(String::as_str)
    }

    pub fn armed(&self) -> bool {
        self.heartbeat.as_ref().is_some_and(|h| {
            h.base_mode
                .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED)
        })
    }

    /// The autopilot's mode (ArduPilot's custom mode number).
    pub fn mode(&self) -> Option<u32> {
        self.heartbeat.as_ref().map(|h| h.custom_mode)
    }

    /// Time since the vehicle's last HEARTBEAT (MAX: none yet).
    pub fn heartbeat_age(&self) -> Duration {
        self.heartbeat_at.map_or(Duration::MAX, |t| t.elapsed())
    }

    /// Whether a HEARTBEAT came after `t`.
    pub fn heartbeat_since(&self, t: Instant) -> bool {
        self.heartbeat_at.is_some_and(|h| h >= t)
    }

    pub fn heartbeat(&self) -> Option<&HEARTBEAT_DATA> {
        self.heartbeat.as_ref()
    }

    pub fn is_ardupilot(&self) -> bool {
        self.heartbeat
            .as_ref()
            .is_some_and(|h| h.autopilot == MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA)
    }

    /// Altitude above home (m), from GLOBAL_POSITION_INT.
    pub fn relative_alt_m(&self) -> Option<f64> {
        self.global.as_ref().map(|g| g.relative_alt as f64 / 1000.0)
    }

    /// On the ground: EXTENDED_SYS_STATE says so, or (without it) the relative altitude is
    /// below half a metre; None while neither has come (a vehicle just met: deciding then
    /// would take a flying one for landed and run the take-off sequence on it).
    pub fn on_ground(&self) -> Option<bool> {
        match (self.landed, self.relative_alt_m()) {
            (Some(l), _) => Some(l == MavLandedState::MAV_LANDED_STATE_ON_GROUND),
            (None, Some(alt)) => Some(alt < 0.5),
            (None, None) => None,
        }
    }

    /// Armed and taking off: EXTENDED_SYS_STATE says taking off or in the air, or the
    /// relative altitude is above half a metre.
    pub fn leaving_ground(&self) -> bool {
        use MavLandedState::{MAV_LANDED_STATE_IN_AIR, MAV_LANDED_STATE_TAKEOFF};
        self.armed()
            && (matches!(
                self.landed,
                Some(MAV_LANDED_STATE_TAKEOFF | MAV_LANDED_STATE_IN_AIR)
            ) || self.relative_alt_m().unwrap_or(0.0) > 0.5)
    }

    /// The last MISSION_CURRENT's seq, with when it came.
    pub fn mission_current(&self) -> Option<(Instant, u16)> {
        self.mission_current
    }

    /// The MISSION_CURRENT changes numbered `from` and later, oldest first (None: the
    /// newest alone), and the number the next change will get. In a fixed array: the
    /// control loop asks every step.
    pub fn current_changes_from(&self, from: Option<u64>) -> ([Option<u16>; CURRENT_CHANGES], u64) {
        let total = self.current_changes_total;
        let oldest = total - self.current_changes.len() as u64;
        let from = from.unwrap_or(total.saturating_sub(1)).max(oldest);
        let mut out = [None; CURRENT_CHANGES];
        let newer = self.current_changes.iter().skip((from - oldest) as usize);
        for (slot, &seq) in out.iter_mut().zip(newer) {
            *slot = Some(seq);
        }
        (out, total)
    }

    fn note_current(&mut self, seq: u16) {
        self.mission_current = Some((Instant::now(), seq));
        if self.current_changes.back() != Some(&seq) {
            if self.current_changes.len() >= CURRENT_CHANGES {
                self.current_changes.pop_front();
            }
            self.current_changes.push_back(seq);
            self.current_changes_total += 1;
        }
    }

    pub fn rejected(&self) -> Rejected {
        self.rejected
    }

    pub fn autopilot_version(&self) -> Option<&AUTOPILOT_VERSION_DATA> {
        self.autopilot_version.as_ref()
    }

    pub fn param(&self, name: &str) -> Option<f32> {
        self.params.get(name).copied()
    }
}

/// What the reader task tells the rest of the agent, besides the state itself.
pub struct Signals {
    /// Bumped on every accepted LOCAL_POSITION_NED (the control step's clock).
    pub ticks: watch::Sender<u64>,
    /// Bumped on every message folded into the state: what `Link::wait_until` waits on.
    pub events: watch::Sender<u64>,
}

impl Signals {
    pub fn new() -> (Signals, watch::Receiver<u64>, watch::Receiver<u64>) {
        let (ticks, tick_rx) = watch::channel(0);
        let (events, event_rx) = watch::channel(0);
        (Signals { ticks, events }, tick_rx, event_rx)
    }
}

/// Fold one received message into the vehicle state (messages of another system than the
/// one first heard are ignored).
pub fn absorb(state: &Mutex<VehicleState>, signals: &Signals, h: MavHeader, msg: MavMessage) {
    {
        let mut s = state.lock().expect("state lock");
        if s.system != 0 && h.system_id as u8 != s.system {
            return;
        }
        fold(&mut s, &signals.ticks, h, msg);
    }
    signals.events.send_modify(|n| *n = n.wrapping_add(1));
}

/// One message into the state. Long: one arm per message kind the agent reads, each a few
/// lines (its check, where it goes, how it is bounded).
fn fold(s: &mut VehicleState, tick_tx: &watch::Sender<u64>, h: MavHeader, msg: MavMessage) {
    match msg {
        MavMessage::HEARTBEAT(hb) if h.component_id == 1 => {
            s.system = h.system_id as u8;
            s.heartbeat = Some(hb);
            s.heartbeat_at = Some(Instant::now());
        }
        MavMessage::ATTITUDE(a) => match telemetry::check_attitude(&a) {
            Ok(()) => s.attitude = Some(a),
            Err(why) => s.rejected.count(why),
        },
        MavMessage::LOCAL_POSITION_NED(l) => {
            let checked = telemetry::check_local(&l)
                .and_then(|()| s.clock.accept(l.time_boot_ms, Instant::now()));
            match checked {
                Ok(()) => {
                    s.local = Some(l);
                    tick_tx.send_modify(|n| *n += 1);
                }
                Err(why) => {
                    s.rejected.count(why);
                    tracing::debug!("dropped LOCAL_POSITION_NED ({why:?}): {l:?}");
                }
            }
        }
        MavMessage::GLOBAL_POSITION_INT(g) => match telemetry::check_global(&g) {
            Ok(()) => s.global = Some(g),
            Err(why) => s.rejected.count(why),
        },
        MavMessage::HOME_POSITION(hp) => match telemetry::check_home(&hp) {
            Ok(()) => s.home = Some(hp),
            Err(why) => s.rejected.count(why),
        },
        MavMessage::EXTENDED_SYS_STATE(e) => s.landed = Some(e.landed_state),
        MavMessage::SYS_STATUS(st) => s.sys_status = Some(st),
        MavMessage::MISSION_CURRENT(mc) => s.note_current(mc.seq),
        MavMessage::COMMAND_ACK(a) => {
            // Bounded: a vehicle that ACKs what nobody waits for cannot grow it.
            if s.acks.len() >= MAX_PENDING_ACKS {
                s.acks.remove(0);
            }
            s.acks.push(a)
        }
        m @ (MavMessage::MISSION_COUNT(_)
        | MavMessage::MISSION_ITEM_INT(_)
        | MavMessage::MISSION_ITEM(_)
        | MavMessage::MISSION_ACK(_)) => {
            if s.mission.len() >= MISSION_BACKLOG {
                s.mission.remove(0);
            }
            s.mission.push(m);
        }
        MavMessage::AUTOPILOT_VERSION(v) => s.autopilot_version = Some(v),
        MavMessage::PARAM_VALUE(p) => {
            let name = p
                .param_id
                .to_str()
                .unwrap_or("")
                .trim_end_matches('\0')
                .to_owned();
            if p.param_value.is_finite()
                && (s.params.len() < MAX_PARAMS || s.params.contains_key(&name))
            {
                s.params.insert(name, p.param_value);
            }
        }
        MavMessage::STATUSTEXT(t) => {
            let text = t
                .text
                .to_str()
                .unwrap_or("")
                .trim_end_matches('\0')
                .to_owned();
            tracing::info!("vehicle: {text}");
            if s.texts.len() >= TEXT_BACKLOG {
                s.texts.pop_front();
            }
            s.texts.push_back(text);
            s.texts_seen += 1;
        }
        _ => {}
    }
}

#[cfg(test)]
#[path = "state_tests.rs"]
mod tests;
