//! What a mission item asks for: the MAV_CMD set ArduCopter flies in AUTO
//! (`ArduCopter/mode_auto.cpp`, `AP_Mission::mission_cmd_from_mavlink`), read from the
//! seven parameters of an item.
//!
//! ArduPilot's three kinds are kept: navigation commands (the vehicle goes somewhere or
//! waits), conditions (they hold back the DO commands after them until they are met) and
//! DO commands (immediate actions). [`crate::sequence`] orders them as AP_Mission does.

use crate::{bad, GeoPoint, Item, MissionError, Position, Raw};
use std::path::Path;

/// What an item asks for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Command {
    /// NAV_WAYPOINT (16), and NAV_SPLINE_WAYPOINT (82) flown as a pass-through waypoint:
    /// fly to the position; hold there `hold_s`; `radius_m` is the acceptance radius
    /// (None: the agent's default, as ArduPilot's WPNAV_RADIUS for a zero radius).
    Waypoint { hold_s: f64, radius_m: Option<f64> },
    /// NAV_TAKEOFF (22): climb to the altitude where the vehicle is.
    Takeoff,
    /// NAV_LOITER_UNLIM (17): hover at the position until the mission is interrupted.
    LoiterUnlimited,
    /// NAV_LOITER_TURNS (18): `turns` circles of `radius_m` about the position, clockwise
    /// seen from above unless `ccw` (ArduPilot: param1 turns, param3 radius, negative for
    /// counter-clockwise; a zero radius is CIRCLE_RADIUS, 10 m by default).
    LoiterTurns {
        turns: f64,
        radius_m: f64,
        ccw: bool,
    },
    /// NAV_LOITER_TIME (19): fly to the position and hover there `time_s`.
    LoiterTime { time_s: f64 },
    /// NAV_LOITER_TO_ALT (31): fly to the position and reach its altitude in hover.
    LoiterToAlt,
    /// NAV_LAND (21): land at the position (or where the vehicle is, for lat/lon 0).
    Land,
    /// NAV_RETURN_TO_LAUNCH (20): return to home and land.
    ReturnToLaunch,
    /// NAV_DELAY (93): hover where the vehicle is for `time_s` (param1 seconds; the
    /// time-of-day form, param1 -1, is refused).
    Delay { time_s: f64 },
    /// CONDITION_DELAY (112): the DO commands after it wait `time_s` from when it starts.
    ConditionDelay { time_s: f64 },
    /// CONDITION_DISTANCE (114): the DO commands after it wait until the vehicle is within
    /// `distance_m` of the leg's waypoint.
    ConditionDistance { distance_m: f64 },
    /// CONDITION_YAW (115): turn the nose to `angle_deg` (clockwise from north, or from the
    /// heading at the time when `relative`), turning `direction` (-1 counter-clockwise,
    /// 1 clockwise, 0 the shorter way) at `rate_deg_s` (0: the vehicle's default).
    ConditionYaw {
        angle_deg: f64,
        rate_deg_s: f64,
        direction: i8,
        relative: bool,
    },
    /// DO_JUMP (177): go on at mission item `target_seq`, `repeat` times (-1: for ever).
    Jump { target_seq: u32, repeat: i32 },
    /// DO_CHANGE_SPEED (178): the legs from this one on fly at most `speed_m_s` (param2,
    /// m/s; None for -1 and other non-positive values, "no change"; infinite for -2, "back
    /// to the default speed", as the MAVLink spec defines it).
    ChangeSpeed { speed_m_s: Option<f64> },
    /// DO_SET_HOME (179): home becomes where the vehicle is (`current`) or the item's
    /// position.
    SetHome { current: bool },
    /// DO_LAND_START (189): a marker for where a landing sequence begins; nothing to do
    /// in AUTO.
    LandStart,
    /// A payload command the autopilot carries out (camera, mount, servo, relay,
    /// gripper, region of interest): sent to it as COMMAND_LONG with the item's seven
    /// parameters at the item's place in the sequence, and its ACK reported.
    Payload { command: u32, params: [f64; 7] },
}

/// The payload commands forwarded to the autopilot ([`Command::Payload`]): each is
/// answered by ArduCopter in GUIDED as a COMMAND_LONG (checked on the trad-heli SITL).
pub const PAYLOAD_COMMANDS: [u32; 19] = [
    181, 182, 183, 184, 195, 197, 201, 202, 203, 205, 206, 211, 530, 531, 532, 1000, 2000, 2001,
    2500,
];

impl Command {
    /// A navigation command: the vehicle goes somewhere or waits there.
    pub fn is_nav(&self) -> bool {
        matches!(
            self,
            Command::Waypoint { .. }
                | Command::Takeoff
                | Command::LoiterUnlimited
                | Command::LoiterTurns { .. }
                | Command::LoiterTime { .. }
                | Command::LoiterToAlt
                | Command::Land
                | Command::ReturnToLaunch
                | Command::Delay { .. }
        )
    }

    /// A condition: the DO commands after it wait until it is met.
    pub fn is_condition(&self) -> bool {
        matches!(
            self,
            Command::ConditionDelay { .. }
                | Command::ConditionDistance { .. }
                | Command::ConditionYaw { .. }
        )
    }

    /// Whether the item carries a position to fly to.
    fn needs_position(&self) -> bool {
        matches!(
            self,
            Command::Waypoint { .. }
                | Command::LoiterUnlimited
                | Command::LoiterTurns { .. }
                | Command::LoiterTime { .. }
                | Command::LoiterToAlt
        )
    }

    /// Whether the parameters 5-7 are a position (lat, lon, alt) at all.
    fn has_position(&self) -> bool {
        self.is_nav() && !matches!(self, Command::Delay { .. })
            || matches!(self, Command::SetHome { current: false })
    }
}

const MAV_FRAME_GLOBAL: u32 = 0;
const MAV_FRAME_LOCAL_NED: u32 = 1;
const MAV_FRAME_MISSION: u32 = 2;
const MAV_FRAME_GLOBAL_RELATIVE_ALT: u32 = 3;
const MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: u32 = 6;

/// A number parameter, NaN (QGroundControl's `null`) read as `default`.
fn or(p: f64, default: f64) -> f64 {
    if p.is_finite() {
        p
    } else {
        default
    }
}

/// The command of one raw item: Ok(None) when the agent does not fly it (the caller lists
/// it), an error when its parameters are out of range.
fn command_of(raw: &Raw, file: &Path) -> Result<Option<Command>, MissionError> {
    let [p1, p2, p3, p4, ..] = raw.params;
    let origin = &raw.origin;
    let non_negative = |p: f64, what: &str| -> Result<f64, MissionError> {
        let v = or(p, 0.0);
        if v < 0.0 {
            return Err(bad(file, origin, format!("{what} {v} is negative")));
        }
        Ok(v)
    };
    Ok(Some(match raw.command {
        16 => Command::Waypoint {
            hold_s: or(p1, 0.0).max(0.0),
            radius_m: (p2.is_finite() && p2 > 0.0).then_some(p2),
        },
        // ArduPilot flies a spline through it; the table makes its own path through the
        // waypoint (param1 is the hold; a spline waypoint has no radius: the default).
        82 => Command::Waypoint {
            hold_s: or(p1, 0.0).max(0.0),
            radius_m: None,
        },
        17 => Command::LoiterUnlimited,
        18 => {
            let turns = non_negative(p1, "the number of turns (param1)")?;
            let r = or(p3, 0.0);
            Command::LoiterTurns {
                turns,
                radius_m: if r == 0.0 { 10.0 } else { r.abs() },
                ccw: r < 0.0,
            }
        }
        19 => Command::LoiterTime {
            time_s: or(p1, 0.0).max(0.0),
        },
        20 => Command::ReturnToLaunch,
        21 => Command::Land,
        22 => Command::Takeoff,
        31 => Command::LoiterToAlt,
        93 => {
            if !(p1.is_finite() && p1 >= 0.0) {
                return Err(bad(
                    file,
                    origin,
                    "NAV_DELAY until a time of day (param1 -1) is not supported: give the delay in seconds in param1".into(),
                ));
            }
            Command::Delay { time_s: p1 }
        }
        112 => Command::ConditionDelay {
            time_s: non_negative(p1, "the delay (param1)")?,
        },
        114 => Command::ConditionDistance {
            distance_m: non_negative(p1, "the distance (param1)")?,
        },
        115 => {
            let angle_deg = or(p1, 0.0);
            if !(0.0..=360.0).contains(&angle_deg) {
                return Err(bad(
                    file,
                    origin,
                    format!("CONDITION_YAW angle {angle_deg} is out of range (0..360 degrees)"),
                ));
            }
            Command::ConditionYaw {
                angle_deg,
                rate_deg_s: or(p2, 0.0).max(0.0),
                direction: or(p3, 0.0).signum() as i8,
                relative: or(p4, 0.0) != 0.0,
            }
        }
        177 => {
            if !(p1.is_finite() && p1 >= 0.0 && p1.fract() == 0.0) {
                return Err(bad(
                    file,
                    origin,
                    format!("DO_JUMP target {p1} is not a mission item number"),
                ));
            }
            let repeat = or(p2, 0.0);
            if repeat.fract() != 0.0 || repeat < -1.0 {
                return Err(bad(
                    file,
                    origin,
                    format!("DO_JUMP repeat count {repeat} is not -1 or a whole number"),
                ));
            }
            Command::Jump {
                target_seq: p1 as u32,
                repeat: repeat.min(i32::MAX as f64) as i32,
            }
        }
        178 => Command::ChangeSpeed {
            speed_m_s: if p2 == -2.0 {
                Some(f64::INFINITY)
            } else {
                (p2.is_finite() && p2 > 0.0).then_some(p2)
            },
        },
        179 => Command::SetHome {
            current: or(p1, 0.0) != 0.0,
        },
        189 => Command::LandStart,
        c if PAYLOAD_COMMANDS.contains(&c) => Command::Payload {
            command: c,
            params: raw.params,
        },
        _ => return Ok(None),
    }))
}

/// One item: None when the agent does not fly its command (the caller lists it).
pub(crate) fn interpret(raw: &Raw, file: &Path) -> Result<Option<Item>, MissionError> {
    let Some(command) = command_of(raw, file)? else {
        return Ok(None);
    };
    let [.., x, y, z] = raw.params;
    let origin = &raw.origin;
    let item = |position| {
        Ok(Some(Item {
            command,
            position,
            seq: raw.seq,
            origin: origin.clone(),
        }))
    };
    if !command.has_position() {
        return item(Position::None {
            alt_m: if z.is_finite() { z } else { 0.0 },
        });
    }
    let needs_position = command.needs_position();
    let zero_latlon = x == 0.0 && y == 0.0;
    if !z.is_finite() && raw.command != 20 {
        return Err(bad(file, origin, format!("altitude {z} is not a number")));
    }
    let position = match raw.frame {
        MAV_FRAME_GLOBAL | MAV_FRAME_GLOBAL_RELATIVE_ALT | MAV_FRAME_GLOBAL_RELATIVE_ALT_INT => {
            if zero_latlon && !needs_position && !matches!(command, Command::SetHome { .. }) {
                Position::None { alt_m: z }
            } else {
                if !(x.is_finite() && x.abs() <= 90.0) {
                    return Err(bad(file, origin, format!("latitude {x} is out of range (-90..90)")));
                }
                if !(y.is_finite() && y.abs() <= 180.0) {
                    return Err(bad(file, origin, format!("longitude {y} is out of range (-180..180)")));
                }
                if zero_latlon {
                    return Err(bad(file, origin, "a position at latitude 0, longitude 0 (unset position?)".into()));
                }
                Position::Global {
                    lat_deg: x,
                    lon_deg: y,
                    alt_m: z,
                    amsl: raw.frame == MAV_FRAME_GLOBAL,
                }
            }
        }
        MAV_FRAME_LOCAL_NED => {
            if !(x.is_finite() && y.is_finite()) {
                return Err(bad(file, origin, "local position is not a number".into()));
            }
            Position::Local {
                north_m: x,
                east_m: y,
                alt_m: -z,
            }
        }
        MAV_FRAME_MISSION if !needs_position => Position::None { alt_m: z },
        other => {
            return Err(bad(
                file,
                origin,
                format!(
                    "frame {other} is not supported for command {} (use 3 GLOBAL_RELATIVE_ALT, 0 GLOBAL, 1 LOCAL_NED, or 2 MISSION for items without a position)",
                    raw.command
                ),
            ))
        }
    };
    item(position)
}

/// A new home of DO_SET_HOME at a position, as a point (None: "where the vehicle is", or a
/// position relative to a home not known here).
pub fn set_home_point(item: &Item, home: Option<GeoPoint>) -> Option<GeoPoint> {
    match (item.command, item.position) {
        (
            Command::SetHome { current: false },
            Position::Global {
                lat_deg,
                lon_deg,
                alt_m,
                amsl,
            },
        ) => Some(GeoPoint {
            lat_deg,
            lon_deg,
            alt_amsl_m: if amsl {
                alt_m
            } else {
                home?.alt_amsl_m + alt_m
            },
        }),
        _ => None,
    }
}
