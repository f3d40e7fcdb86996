//! Telemetry messages and per-link stream rates, grouped as ArduPilot groups them
//! (mavlink.md 2.3): REQUEST_DATA_STREAM sets a whole group, MAV_CMD_SET_MESSAGE_INTERVAL one
//! message. HEARTBEAT always goes at 1 Hz on every link.

// ArduPilot still speaks the deprecated parts of MAVLink (MISSION_REQUEST, MISSION_ITEM,
// SET_MODE, the *_INT global frames, BODY_OFFSET_NED), so a faithful vehicle uses them.
#![allow(deprecated)]

use super::battery;
use super::{Landed, LinkId, Mode, Nav, Outgoing, Peer, Vehicle};
use mavlink::dialects::ardupilotmega::*;
use std::collections::{BTreeMap, HashMap};

/// Message ids the vehicle can produce.
pub mod id {
    pub use ma_link::message_id::{
        ATTITUDE, AUTOPILOT_VERSION, BATTERY_STATUS, EKF_STATUS_REPORT, EXTENDED_SYS_STATE,
        GLOBAL_POSITION_INT, GPS_RAW_INT, HEARTBEAT, HOME_POSITION, LOCAL_POSITION_NED,
        MISSION_CURRENT, POSITION_TARGET_LOCAL_NED, RC_CHANNELS, SERVO_OUTPUT_RAW, SYSTEM_TIME,
        SYS_STATUS, VFR_HUD,
    };
    /// Every message this vehicle can stream (a SET_MESSAGE_INTERVAL for another is FAILED).
    pub const STREAMABLE: [u32; 17] = [
        HEARTBEAT,
        SYS_STATUS,
        SYSTEM_TIME,
        GPS_RAW_INT,
        ATTITUDE,
        LOCAL_POSITION_NED,
        GLOBAL_POSITION_INT,
        MISSION_CURRENT,
        RC_CHANNELS,
        VFR_HUD,
        POSITION_TARGET_LOCAL_NED,
        BATTERY_STATUS,
        AUTOPILOT_VERSION,
        EKF_STATUS_REPORT,
        HOME_POSITION,
        EXTENDED_SYS_STATE,
        SERVO_OUTPUT_RAW,
    ];
}

/// ArduPilot stream groups (ids of MAV_DATA_STREAM) and the messages we send in each.
/// POSITION_TARGET_LOCAL_NED's group is not confirmed in ArduPilot's source; we put it with
/// EXTENDED_STATUS, and SET_MESSAGE_INTERVAL sets it on its own.
pub fn group(stream: u8) -> &'static [u32] {
    use id::*;
    match stream {
        2 => &[
            SYS_STATUS,
            MISSION_CURRENT,
            GPS_RAW_INT,
            POSITION_TARGET_LOCAL_NED,
            EXTENDED_SYS_STATE,
        ],
        // RC_CHANNELS group: ArduPilot sends SERVO_OUTPUT_RAW with RC_CHANNELS (MSG_SERVO_OUTPUT_RAW in STREAM_RC_CHANNELS).
        3 => &[SERVO_OUTPUT_RAW, RC_CHANNELS],
        6 => &[GLOBAL_POSITION_INT, LOCAL_POSITION_NED],
        10 => &[ATTITUDE],
        11 => &[VFR_HUD],
        12 => &[SYSTEM_TIME, EKF_STATUS_REPORT],
        _ => &[],
    }
}

/// Reported as ArduPilot 4.6.0 official, so version-aware clients behave.
pub const FLIGHT_SW_VERSION: u32 = (4 << 24) | (6 << 16) | 255;
/// AUTOPILOT_VERSION uid: "XCELL60".
pub const UID: u64 = 0x0058_4345_4c4c_3630;

const ALL_GROUPS: [u8; 6] = [2, 3, 6, 10, 11, 12];

/// Rates a new link starts with under `--lenient`, Hz, per group: as if a ground station
/// had asked for the usual 2-4 Hz (MAVProxy asks for 4 Hz of everything on connect
/// anyway). Strict (the default), a new link gets HEARTBEAT only until it asks, as
/// ArduPilot's SRn_ rates start at 0.
const DEFAULT_GROUP_HZ: [(u8, f64); 5] = [(2, 2.0), (6, 4.0), (10, 4.0), (11, 4.0), (12, 1.0)];

/// Per-link message intervals (simulated seconds) and when each is next due.
#[derive(Clone, Debug, Default)]
pub struct Streams {
    interval_s: BTreeMap<u32, f64>,
    next_s: BTreeMap<u32, f64>,
}

impl Streams {
    pub fn with_defaults(lenient: bool) -> Self {
        let mut s = Self::default();
        s.set(id::HEARTBEAT, Some(1.0));
        if lenient {
            for (g, hz) in DEFAULT_GROUP_HZ {
                s.set_group(g, hz);
            }
        }
        s
    }

    fn set(&mut self, msg: u32, interval_s: Option<f64>) {
        match interval_s {
            Some(i) if i > 0.0 => {
                self.interval_s.insert(msg, i);
                self.next_s.entry(msg).or_insert(0.0);
            }
            _ => {
                self.interval_s.remove(&msg);
                self.next_s.remove(&msg);
            }
        }
    }

    /// REQUEST_DATA_STREAM: rate 0 or stop turns the group off.
    pub fn set_group(&mut self, stream: u8, hz: f64) {
        let groups: Vec<u8> = if stream == 0 {
            ALL_GROUPS.to_vec()
        } else {
            vec![stream]
        };
        for g in groups {
            for &m in group(g) {
                self.set(m, (hz > 0.0).then(|| 1.0 / hz.min(50.0)));
            }
        }
    }

    /// Messages due at `now_s`, advancing their schedule.
    pub fn due(&mut self, now_s: f64) -> Vec<u32> {
        let mut out = Vec::new();
        for (&m, next) in self.next_s.iter_mut() {
            if now_s + 1e-9 >= *next {
                let i = self.interval_s[&m];
                *next = if now_s - *next > i {
                    now_s + i
                } else {
                    *next + i
                };
                out.push(m);
            }
        }
        out
    }
}

/// Every link's streams.
#[derive(Clone, Debug, Default)]
pub struct LinkStreams {
    links: HashMap<LinkId, Streams>,
    /// Streams before being asked (`--lenient`).
    pub lenient: bool,
}

impl LinkStreams {
    pub fn open(&mut self, link: LinkId) {
        self.links
            .insert(link, Streams::with_defaults(self.lenient));
    }
    pub fn close(&mut self, link: LinkId) {
        self.links.remove(&link);
    }
    pub fn get_mut(&mut self, link: LinkId) -> Option<&mut Streams> {
        self.links.get_mut(&link)
    }
    pub fn links(&self) -> Vec<LinkId> {
        let mut v: Vec<LinkId> = self.links.keys().copied().collect();
        v.sort();
        v
    }
}

/// gyro, accel, mag, baro, GPS, rate control, attitude, yaw, z, xy, motors, RC, AHRS, battery
const SENSORS: u32 = 0x1
    | 0x2
    | 0x4
    | 0x8
    | 0x20
    | 0x400
    | 0x800
    | 0x1000
    | 0x2000
    | 0x4000
    | 0x8000
    | 0x10000
    | 0x200000
    | 0x2000000;
/// Like ArduPilot: the geofence is present and healthy (not breached) but not enabled.
const GEOFENCE: u32 = 0x100000;
/// MAV_SYS_STATUS_PREARM_CHECK.
const PREARM: u32 = 0x1000_0000;

fn sensors(bits: u32) -> MavSysStatusSensor {
    MavSysStatusSensor::from_bits_truncate(bits)
}

impl Vehicle {
    pub fn heartbeat(&self) -> MavMessage {
        let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED
            | MavModeFlag::MAV_MODE_FLAG_MANUAL_INPUT_ENABLED;
        if self.mode.position_controlled() {
            base |= MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED;
        }
        if self.armed {
            base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
        }
        let status = if self.sim.on_ground {
            MavState::MAV_STATE_STANDBY
        } else {
            MavState::MAV_STATE_ACTIVE
        };
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: self.mode as u32,
            mavtype: MavType::MAV_TYPE_HELICOPTER,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode: base,
            system_status: status,
            mavlink_version: 3,
        })
    }

    pub fn mission_current(&self) -> MavMessage {
        self.missions.mission_current()
    }

    pub fn home_position(&self) -> MavMessage {
        let h = self.home_item();
        let home = self.home();
        // Home in the local frame, whose origin is the boot home (ArduPilot: EKF origin).
        let (x, y) = self.cfg.home.to_ned(home.lat_deg, home.lon_deg);
        MavMessage::HOME_POSITION(HOME_POSITION_DATA {
            latitude: h.lat_e7,
            longitude: h.lon_e7,
            altitude: (home.alt_amsl_m * 1000.0).round() as i32,
            x: x as f32,
            y: y as f32,
            z: (self.cfg.home.alt_amsl_m - home.alt_amsl_m) as f32,
            q: [1.0, 0.0, 0.0, 0.0],
            time_usec: self.unix_us(),
            ..Default::default()
        })
    }

    /// What the vehicle says it is, as `ma-agent identity` reads it and a library
    /// characterized on it records (`[meta.identity]`, `agent::identity`): HEARTBEAT
    /// autopilot and type, firmware, uid and the parameters that shape the response.
    pub fn identity_toml(&self) -> toml::Value {
        let fw = FLIGHT_SW_VERSION;
        let mut params = toml::map::Map::new();
        for name in ["ANGLE_MAX", "ATC_RATE_Y_MAX", "FRAME_CLASS", "WPNAV_ACCEL"] {
            let id =
                super::params::Params::id(name).expect("the vehicle has its response parameters");
            params.insert(name.into(), toml::Value::Float(self.params.get(id) as f64));
        }
        let mut t = toml::map::Map::new();
        t.insert("autopilot".into(), "MAV_AUTOPILOT_ARDUPILOTMEGA".into());
        t.insert(
            "firmware".into(),
            format!(
                "{}.{}.{}-official",
                fw >> 24,
                (fw >> 16) & 0xff,
                (fw >> 8) & 0xff
            )
            .into(),
        );
        t.insert("mav_type".into(), "MAV_TYPE_HELICOPTER".into());
        t.insert("uid".into(), format!("{UID:#x}").into());
        t.insert("params".into(), toml::Value::Table(params));
        toml::Value::Table(t)
    }

    pub fn autopilot_version(&self) -> MavMessage {
        use MavProtocolCapability as C;
        MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
            capabilities: C::MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
                | C::MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | C::MAV_PROTOCOL_CAPABILITY_MISSION_INT
                | C::MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | C::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                | C::MAV_PROTOCOL_CAPABILITY_MAVLINK2
                | C::MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
                | C::MAV_PROTOCOL_CAPABILITY_MISSION_RALLY,
            flight_sw_version: FLIGHT_SW_VERSION,
            uid: UID,
            ..Default::default()
        })
    }

    fn rc8_pwm(&self) -> u16 {
        match self.rc8_override {
            Some((pwm, _)) => pwm,
            None if self.interlock_on => 2000,
            None => 1000,
        }
    }

    /// Build one telemetry message by id (None if this vehicle does not produce it).
    pub fn message(&self, msg_id: u32) -> Option<MavMessage> {
        if !self.position_ok()
            && matches!(
                msg_id,
                id::LOCAL_POSITION_NED | id::GLOBAL_POSITION_INT | id::HOME_POSITION
            )
        {
            return None; // no position estimate yet, so neither a position nor a home
        }
        let e = &self.est;
        let t = self.time_boot_ms();
        let home = self.cfg.home;
        let (lat, lon) = home.to_geo(e.pos_ned_m[0], e.pos_ned_m[1]);
        let alt_rel = e.altitude_m();
        let heading_deg = e.yaw_rad.to_degrees().rem_euclid(360.0);
        Some(match msg_id {
            id::HEARTBEAT => self.heartbeat(),
            id::SYS_STATUS => MavMessage::SYS_STATUS(SYS_STATUS_DATA {
                // The pre-arm bit, as ArduPilot: present and enabled always, healthy once
                // the pre-arm checks pass (ground stations and MAVSDK wait for it).
                onboard_control_sensors_present: sensors(SENSORS | GEOFENCE | PREARM),
                onboard_control_sensors_enabled: sensors(SENSORS | PREARM),
                onboard_control_sensors_health: sensors(
                    SENSORS
                        | GEOFENCE
                        | if self.prearm_failure().is_none() {
                            PREARM
                        } else {
                            0
                        },
                ),
                load: 200,
                voltage_battery: (self.battery.voltage_v() * 1000.0).round() as u16,
                current_battery: (self.battery.current_a * 100.0).round() as i16,
                battery_remaining: (self.battery.remaining() * 100.0).round() as i8,
                ..Default::default()
            }),
            id::SYSTEM_TIME => MavMessage::SYSTEM_TIME(SYSTEM_TIME_DATA {
                time_unix_usec: self.unix_us(),
                time_boot_ms: t,
            }),
            id::GPS_RAW_INT => MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
                time_usec: self.unix_us(),
                lat: (lat * 1e7).round() as i32,
                lon: (lon * 1e7).round() as i32,
                alt: ((home.alt_amsl_m + alt_rel) * 1000.0).round() as i32,
                eph: 70,
                epv: 120,
                vel: (e.vel_ned_m_s.xy().norm() * 100.0) as u16,
                cog: (e.vel_ned_m_s[1]
                    .atan2(e.vel_ned_m_s[0])
                    .to_degrees()
                    .rem_euclid(360.0)
                    * 100.0) as u16,
                fix_type: GpsFixType::GPS_FIX_TYPE_RTK_FIXED,
                satellites_visible: 14,
                ..Default::default()
            }),
            id::ATTITUDE => MavMessage::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: t,
                roll: e.roll_rad as f32,
                pitch: e.pitch_rad as f32,
                yaw: e.yaw_rad as f32,
                rollspeed: e.rates_rad_s[0] as f32,
                pitchspeed: e.rates_rad_s[1] as f32,
                yawspeed: e.rates_rad_s[2] as f32,
            }),
            id::LOCAL_POSITION_NED => MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                time_boot_ms: t,
                x: e.pos_ned_m[0] as f32,
                y: e.pos_ned_m[1] as f32,
                z: e.pos_ned_m[2] as f32,
                vx: e.vel_ned_m_s[0] as f32,
                vy: e.vel_ned_m_s[1] as f32,
                vz: e.vel_ned_m_s[2] as f32,
            }),
            id::GLOBAL_POSITION_INT => MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
                time_boot_ms: t,
                lat: (lat * 1e7).round() as i32,
                lon: (lon * 1e7).round() as i32,
                alt: ((home.alt_amsl_m + alt_rel) * 1000.0).round() as i32,
                // Above home, which DO_SET_HOME may have moved off the origin.
                relative_alt: ((home.alt_amsl_m + alt_rel - self.home().alt_amsl_m) * 1000.0)
                    .round() as i32,
                vx: (e.vel_ned_m_s[0] * 100.0).round() as i16,
                vy: (e.vel_ned_m_s[1] * 100.0).round() as i16,
                vz: (e.vel_ned_m_s[2] * 100.0).round() as i16,
                hdg: (heading_deg * 100.0).round() as u16 % 36000,
            }),
            id::MISSION_CURRENT => self.mission_current(),
            id::RC_CHANNELS => MavMessage::RC_CHANNELS(RC_CHANNELS_DATA {
                time_boot_ms: t,
                chan1_raw: 1500,
                chan2_raw: 1500,
                chan3_raw: 1000,
                chan4_raw: 1500,
                chan8_raw: self.rc8_pwm(),
                chancount: 8,
                rssi: 255,
                ..Default::default()
            }),
            id::VFR_HUD => MavMessage::VFR_HUD(VFR_HUD_DATA {
                airspeed: (e.vel_ned_m_s - self.sim.wind_ned()).norm() as f32,
                groundspeed: e.vel_ned_m_s.xy().norm() as f32,
                alt: (home.alt_amsl_m + alt_rel) as f32,
                climb: -e.vel_ned_m_s[2] as f32,
                heading: heading_deg.round() as i16 % 360,
                throttle: (self.sim.aux.throttle * 100.0).round() as u16,
            }),
            id::POSITION_TARGET_LOCAL_NED => self.position_target_feedback()?,
            id::AUTOPILOT_VERSION => self.autopilot_version(),
            id::EKF_STATUS_REPORT => MavMessage::EKF_STATUS_REPORT(EKF_STATUS_REPORT_DATA {
                velocity_variance: 0.01,
                pos_horiz_variance: 0.01,
                pos_vert_variance: 0.01,
                compass_variance: 0.01,
                terrain_alt_variance: 0.0,
                flags: EkfStatusFlags::from_bits_truncate(1 | 2 | 4 | 8 | 16 | 32 | 64 | 256 | 512),
                airspeed_variance: 0.0,
            }),
            id::HOME_POSITION => self.home_position(),
            id::BATTERY_STATUS => {
                let b = &self.battery;
                let mut voltages = [u16::MAX; 10];
                let cell_mv = (b.cell_v() * 1000.0).round() as u16;
                voltages[..battery::CELLS].fill(cell_mv);
                MavMessage::BATTERY_STATUS(BATTERY_STATUS_DATA {
                    current_consumed: b.consumed_mah.round() as i32,
                    energy_consumed: (b.energy_j / 100.0).round() as i32,
                    temperature: i16::MAX,
                    voltages,
                    current_battery: (b.current_a * 100.0).round() as i16,
                    id: 0,
                    battery_function: MavBatteryFunction::MAV_BATTERY_FUNCTION_ALL,
                    mavtype: MavBatteryType::MAV_BATTERY_TYPE_LIPO,
                    battery_remaining: (b.remaining() * 100.0).round() as i8,
                    ..Default::default()
                })
            }
            id::SERVO_OUTPUT_RAW => self.payload.servo_output_raw(t.wrapping_mul(1000)),
            id::EXTENDED_SYS_STATE => MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
                vtol_state: MavVtolState::MAV_VTOL_STATE_UNDEFINED,
                landed_state: match self.landed() {
                    Landed::OnGround => MavLandedState::MAV_LANDED_STATE_ON_GROUND,
                    Landed::InAir => MavLandedState::MAV_LANDED_STATE_IN_AIR,
                    Landed::Takeoff => MavLandedState::MAV_LANDED_STATE_TAKEOFF,
                    Landed::Landing => MavLandedState::MAV_LANDED_STATE_LANDING,
                },
            }),
            _ => return None,
        })
    }

    /// ArduCopter sends the guided target in LOCAL_NED, velocity or position form, only in
    /// GUIDED (mavlink.md 3.3).
    fn position_target_feedback(&self) -> Option<MavMessage> {
        if self.mode != Mode::Guided {
            return None;
        }
        let t = self.time_boot_ms();
        let (mask, x, y, z, v) = match self.nav {
            Nav::Velocity { vel_ned, .. } => (3079, 0.0, 0.0, 0.0, vel_ned),
            Nav::Hold {
                north_m, east_m, ..
            } => (3576, north_m, east_m, -self.h_cmd_m, Default::default()),
            Nav::Position {
                north_m,
                east_m,
                alt_m,
                ..
            } => (3576, north_m, east_m, -alt_m, Default::default()),
            Nav::Takeoff {
                alt_m,
                north_m,
                east_m,
                ..
            } => (3576, north_m, east_m, -alt_m, Default::default()),
            _ => return None,
        };
        Some(MavMessage::POSITION_TARGET_LOCAL_NED(
            POSITION_TARGET_LOCAL_NED_DATA {
                time_boot_ms: t,
                x: x as f32,
                y: y as f32,
                z: z as f32,
                vx: v[0] as f32,
                vy: v[1] as f32,
                vz: v[2] as f32,
                type_mask: PositionTargetTypemask::from_bits_truncate(mask),
                coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
                ..Default::default()
            },
        ))
    }

    /// Stream-rate requests (REQUEST_DATA_STREAM, MAV_CMD_SET_MESSAGE_INTERVAL); true if
    /// the message was one of them.
    pub fn handle_stream_request(
        &mut self,
        streams: &mut Streams,
        peer: Peer,
        msg: &MavMessage,
    ) -> bool {
        match msg {
            MavMessage::REQUEST_DATA_STREAM(r) => {
                let hz = if r.start_stop == 0 {
                    0.0
                } else {
                    r.req_message_rate as f64
                };
                streams.set_group(r.req_stream_id as u8, hz);
                true
            }
            MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL => {
                let msg_id = c.param1 as u32;
                let interval_us = c.param2;
                let result =
                    // Known messages are accepted even when they cannot be sent yet (no
                    // position estimate), as ArduPilot does.
                    if !id::STREAMABLE.contains(&msg_id) {
                        MavResult::MAV_RESULT_FAILED
                    } else {
                        if interval_us < 0.0 {
                            streams.set(msg_id, None);
                        } else if interval_us == 0.0 {
                            let default = if msg_id == id::HEARTBEAT { 1.0 } else { 0.25 };
                            streams.set(msg_id, Some(default));
                        } else {
                            streams.set(msg_id, Some((interval_us as f64 / 1e6).max(0.01)));
                        }
                        MavResult::MAV_RESULT_ACCEPTED
                    };
                self.outbox.push(Outgoing::to(
                    peer.link,
                    MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
                        command: c.command,
                        result,
                        target_system: peer.system,
                        target_component: peer.component,
                        ..Default::default()
                    }),
                ));
                true
            }
            _ => false,
        }
    }

    /// The telemetry due on every link now.
    pub fn telemetry(&self, links: &mut LinkStreams) -> Vec<Outgoing> {
        let now = self.time_s();
        let mut out = Vec::new();
        for link in links.links() {
            let Some(streams) = links.get_mut(link) else {
                continue;
            };
            for m in streams.due(now) {
                if let Some(msg) = self.message(m) {
                    out.push(Outgoing::to(link, msg));
                }
            }
        }
        out
    }
}
