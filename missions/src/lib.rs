//! Mission files users bring: QGroundControl WPL 110 (`.waypoints`, what MAVProxy's
//! `wp save` and Mission Planner write) and QGroundControl `.plan` (JSON).
//!
//! Both are read into the same [`Mission`]: an optional home (item 0 of a WPL file, the
//! `plannedHomePosition` of a plan) and the items after it, each keeping where it came from
//! (file and line, or JSON path) so that every error can say so. Only what the guidance
//! agent flies is accepted, and anything else is an error before take-off:
//! commands NAV_WAYPOINT (16), NAV_LOITER_TIME (19), NAV_RETURN_TO_LAUNCH (20), NAV_LAND
//! (21), NAV_TAKEOFF (22); frames GLOBAL (0, altitude AMSL), GLOBAL_RELATIVE_ALT (3),
//! GLOBAL_RELATIVE_ALT_INT (6), LOCAL_NED (1: x north, y east, z down, metres from home)
//! and MISSION (2, for items without a position).

use std::path::{Path, PathBuf};

/// A geodetic point: degrees and metres above mean sea level.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeoPoint {
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub alt_amsl_m: f64,
}

/// Where an item's position is given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Position {
    /// Latitude/longitude (degrees); `alt_m` relative to home unless `amsl`.
    Global {
        lat_deg: f64,
        lon_deg: f64,
        alt_m: f64,
        amsl: bool,
    },
    /// Metres from home: north, east, and altitude above home (up).
    Local {
        north_m: f64,
        east_m: f64,
        alt_m: f64,
    },
    /// No position (RTL), or "here" (lat/lon 0 on take-off and land).
    None { alt_m: f64 },
}

/// What an item asks for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Command {
    /// Fly to the position and reach it in hover; hold there `hold_s`; `radius_m` is the
    /// acceptance radius (None: the agent's default).
    Waypoint { hold_s: f64, radius_m: Option<f64> },
    /// Climb to the altitude where the vehicle is.
    Takeoff,
    /// Fly to the position and hover there `time_s`.
    LoiterTime { time_s: f64 },
    /// Land at the position (or where the vehicle is, for lat/lon 0).
    Land,
    /// Return to home and land.
    ReturnToLaunch,
}

/// One mission item and where it was read.
#[derive(Clone, Debug, PartialEq)]
pub struct Item {
    pub command: Command,
    pub position: Position,
    /// "line 3" or "mission.items[2]".
    pub origin: String,
}

/// A mission file, read.
#[derive(Clone, Debug, PartialEq)]
pub struct Mission {
    pub file: PathBuf,
    pub home: Option<GeoPoint>,
    pub items: Vec<Item>,
    /// Items the agent cannot fly, left out ([`load_skipping`]; the strict readers refuse
    /// a mission with any).
    pub skipped: Vec<Unsupported>,
}

/// A mission item of a command the agent does not fly.
#[derive(Clone, Debug, PartialEq)]
pub struct Unsupported {
    pub command: u32,
    /// "line 7" or "mission.items[3]".
    pub origin: String,
}

impl Unsupported {
    /// "line 7: command 177 (DO_JUMP)".
    pub fn describe(&self) -> String {
        match command_name(self.command) {
            Some(n) => format!("{}: command {} ({n})", self.origin, self.command),
            None => format!("{}: command {}", self.origin, self.command),
        }
    }
}

/// MAVLink names of the mission commands ground stations write (MAV_CMD).
pub fn command_name(command: u32) -> Option<&'static str> {
    Some(match command {
        16 => "NAV_WAYPOINT",
        17 => "NAV_LOITER_UNLIM",
        18 => "NAV_LOITER_TURNS",
        19 => "NAV_LOITER_TIME",
        20 => "NAV_RETURN_TO_LAUNCH",
        21 => "NAV_LAND",
        22 => "NAV_TAKEOFF",
        31 => "NAV_LOITER_TO_ALT",
        82 => "NAV_SPLINE_WAYPOINT",
        84 => "NAV_VTOL_TAKEOFF",
        85 => "NAV_VTOL_LAND",
        92 => "NAV_GUIDED_ENABLE",
        93 => "NAV_DELAY",
        112 => "CONDITION_DELAY",
        113 => "CONDITION_CHANGE_ALT",
        114 => "CONDITION_DISTANCE",
        115 => "CONDITION_YAW",
        177 => "DO_JUMP",
        178 => "DO_CHANGE_SPEED",
        179 => "DO_SET_HOME",
        181 => "DO_SET_RELAY",
        182 => "DO_REPEAT_RELAY",
        183 => "DO_SET_SERVO",
        184 => "DO_REPEAT_SERVO",
        189 => "DO_LAND_START",
        195 => "DO_SET_ROI_LOCATION",
        197 => "DO_SET_ROI_NONE",
        201 => "DO_SET_ROI",
        202 => "DO_DIGICAM_CONFIGURE",
        203 => "DO_DIGICAM_CONTROL",
        205 => "DO_MOUNT_CONTROL",
        206 => "DO_SET_CAM_TRIGG_DIST",
        211 => "DO_GRIPPER",
        530 => "SET_CAMERA_MODE",
        531 => "SET_CAMERA_ZOOM",
        532 => "SET_CAMERA_FOCUS",
        1000 => "DO_GIMBAL_MANAGER_PITCHYAW",
        2000 => "IMAGE_START_CAPTURE",
        2001 => "IMAGE_STOP_CAPTURE",
        2500 => "VIDEO_START_CAPTURE",
        2501 => "VIDEO_STOP_CAPTURE",
        _ => return None,
    })
}

/// The commands the agent flies, for messages.
const FLOWN: &str = "NAV_WAYPOINT 16, NAV_SPLINE_WAYPOINT 82 (as a pass-through waypoint), NAV_LOITER_TIME 19, NAV_RETURN_TO_LAUNCH 20, NAV_LAND 21, NAV_TAKEOFF 22";

impl Mission {
    /// The strict readers' rule: an error listing every item the agent cannot fly, by line.
    fn refuse_skipped(self) -> Result<Mission, MissionError> {
        if self.skipped.is_empty() {
            return Ok(self);
        }
        let list: Vec<String> = self
            .skipped
            .iter()
            .map(|u| match command_name(u.command) {
                Some(n) => format!("{}: command {} is not supported ({n})", u.origin, u.command),
                None => format!("{}: command {} is not supported", u.origin, u.command),
            })
            .collect();
        Err(MissionError::Format {
            file: self.file,
            message: format!(
                "{} (the agent flies {FLOWN}; --skip-unsupported flies the rest)",
                list.join("; ")
            ),
        })
    }
}

/// Why a mission file was refused.
#[derive(Debug, thiserror::Error)]
pub enum MissionError {
    #[error("{file}")]
    Io {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("{file}: {origin}: {message}")]
    Bad {
        file: PathBuf,
        origin: String,
        message: String,
    },
    #[error("{file}: {message}")]
    Format { file: PathBuf, message: String },
}

const MAV_FRAME_GLOBAL: u32 = 0;
const MAV_FRAME_LOCAL_NED: u32 = 1;
const MAV_FRAME_MISSION: u32 = 2;
const MAV_FRAME_GLOBAL_RELATIVE_ALT: u32 = 3;
const MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: u32 = 6;

/// Read a mission file; the format is chosen by the content (a `QGC WPL` header or JSON).
/// Items of commands the agent does not fly are refused, all of them listed by line.
pub fn load(path: impl AsRef<Path>) -> Result<Mission, MissionError> {
    load_skipping(path)?.refuse_skipped()
}

/// [`load`], with the items of commands the agent does not fly left out and listed in
/// [`Mission::skipped`] (`ma-agent fly --skip-unsupported`).
pub fn load_skipping(path: impl AsRef<Path>) -> Result<Mission, MissionError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| MissionError::Io {
        file: path.to_owned(),
        source,
    })?;
    parse_skipping(&text, path)
}

/// Parse mission text (`file` names it in errors); unsupported commands are refused.
pub fn parse(text: &str, file: &Path) -> Result<Mission, MissionError> {
    parse_skipping(text, file)?.refuse_skipped()
}

/// [`parse`], with unsupported commands left out and listed in [`Mission::skipped`].
pub fn parse_skipping(text: &str, file: &Path) -> Result<Mission, MissionError> {
    let trimmed = text.trim_start_matches('\u{feff}').trim_start();
    if trimmed.starts_with("QGC WPL") {
        parse_wpl(text, file)
    } else if trimmed.starts_with('{') {
        parse_plan(text, file)
    } else {
        Err(MissionError::Format {
            file: file.to_owned(),
            message: "not a mission file: expected a `QGC WPL 110` header or a QGroundControl .plan (JSON)"
                .into(),
        })
    }
}

/// The raw fields of one item, before interpretation.
struct Raw {
    command: u32,
    frame: u32,
    params: [f64; 7],
    origin: String,
}

fn bad(file: &Path, origin: &str, message: String) -> MissionError {
    MissionError::Bad {
        file: file.to_owned(),
        origin: origin.to_owned(),
        message,
    }
}

/// One item: None when the agent does not fly its command (the caller lists it).
fn interpret(raw: &Raw, file: &Path) -> Result<Option<Item>, MissionError> {
    let [p1, p2, _p3, _p4, x, y, z] = raw.params;
    let origin = &raw.origin;
    let command = match raw.command {
        16 => Command::Waypoint {
            hold_s: if p1.is_finite() { p1.max(0.0) } else { 0.0 },
            radius_m: (p2.is_finite() && p2 > 0.0).then_some(p2),
        },
        // ArduPilot flies a spline through it; the table makes its own path through the
        // waypoint (param1 is the hold; a spline waypoint has no radius: the default).
        82 => Command::Waypoint {
            hold_s: if p1.is_finite() { p1.max(0.0) } else { 0.0 },
            radius_m: None,
        },
        19 => Command::LoiterTime {
            time_s: if p1.is_finite() { p1.max(0.0) } else { 0.0 },
        },
        20 => Command::ReturnToLaunch,
        21 => Command::Land,
        22 => Command::Takeoff,
        _ => return Ok(None),
    };
    let needs_position = matches!(
        command,
        Command::Waypoint { .. } | Command::LoiterTime { .. }
    );
    let zero_latlon = x == 0.0 && y == 0.0;
    if !z.is_finite() && raw.command != 20 {
        return Err(bad(file, origin, format!("altitude {z} is not a number")));
    }
    let position = match raw.frame {
        MAV_FRAME_GLOBAL | MAV_FRAME_GLOBAL_RELATIVE_ALT | MAV_FRAME_GLOBAL_RELATIVE_ALT_INT => {
            if zero_latlon && !needs_position {
                Position::None { alt_m: z }
            } else {
                if !(x.is_finite() && x.abs() <= 90.0) {
                    return Err(bad(file, origin, format!("latitude {x} is out of range (-90..90)")));
                }
                if !(y.is_finite() && y.abs() <= 180.0) {
                    return Err(bad(file, origin, format!("longitude {y} is out of range (-180..180)")));
                }
                if zero_latlon {
                    return Err(bad(file, origin, "a waypoint at latitude 0, longitude 0 (unset position?)".into()));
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
    Ok(Some(Item {
        command,
        position,
        origin: origin.clone(),
    }))
}

/// Sorts an interpreted item into the mission's items or its skipped ones.
fn push(
    raw: &Raw,
    file: &Path,
    items: &mut Vec<Item>,
    skipped: &mut Vec<Unsupported>,
) -> Result<(), MissionError> {
    match interpret(raw, file)? {
        Some(item) => items.push(item),
        None => skipped.push(Unsupported {
            command: raw.command,
            origin: raw.origin.clone(),
        }),
    }
    Ok(())
}

fn parse_wpl(text: &str, file: &Path) -> Result<Mission, MissionError> {
    let mut lines = text.lines().enumerate();
    let (_, header) = lines.next().expect("parse checked the header");
    let header = header.trim_start_matches('\u{feff}').trim();
    if !matches!(header, "QGC WPL 110" | "QGC WPL 100" | "QGC WPL PB 110") {
        return Err(bad(
            file,
            "line 1",
            format!("unsupported header {header:?} (expected `QGC WPL 110`)"),
        ));
    }
    let mut home = None;
    let mut items = Vec::new();
    let mut skipped = Vec::new();
    let mut first = true;
    for (i, line) in lines {
        let lineno = i + 1;
        let origin = format!("line {lineno}");
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = t.split_whitespace().collect();
        if fields.len() != 12 {
            return Err(bad(
                file,
                &origin,
                format!("expected 12 tab-separated fields (INDEX CURRENT FRAME COMMAND P1-P4 X Y Z AUTOCONTINUE), found {}", fields.len()),
            ));
        }
        let int = |k: usize, name: &str| -> Result<u32, MissionError> {
            fields[k].parse::<u32>().map_err(|_| {
                bad(
                    file,
                    &origin,
                    format!("{name} {:?} is not a non-negative integer", fields[k]),
                )
            })
        };
        let index = int(0, "index")?;
        let frame = int(2, "frame")?;
        let command = int(3, "command")?;
        let mut params = [0.0; 7];
        for (k, p) in params.iter_mut().enumerate() {
            *p = fields[4 + k].parse::<f64>().map_err(|_| {
                bad(
                    file,
                    &origin,
                    format!("parameter {} {:?} is not a number", k + 1, fields[4 + k]),
                )
            })?;
        }
        if first {
            first = false;
            // Item 0 is home (Mission Planner, MAVProxy and ArduPilot).
            if index == 0 {
                if !(params[4].abs() <= 90.0 && params[5].abs() <= 180.0) {
                    return Err(bad(
                        file,
                        &origin,
                        "home latitude/longitude out of range".into(),
                    ));
                }
                if params[4] != 0.0 || params[5] != 0.0 {
                    home = Some(GeoPoint {
                        lat_deg: params[4],
                        lon_deg: params[5],
                        alt_amsl_m: params[6],
                    });
                }
                continue;
            }
        }
        push(
            &Raw {
                command,
                frame,
                params,
                origin,
            },
            file,
            &mut items,
            &mut skipped,
        )?;
    }
    if items.is_empty() && skipped.is_empty() {
        return Err(MissionError::Format {
            file: file.to_owned(),
            message: "the mission has no items after home".into(),
        });
    }
    Ok(Mission {
        file: file.to_owned(),
        home,
        items,
        skipped,
    })
}

fn parse_plan(text: &str, file: &Path) -> Result<Mission, MissionError> {
    let fmt = |message: String| MissionError::Format {
        file: file.to_owned(),
        message,
    };
    let v: serde_json::Value =
        serde_json::from_str(text).map_err(|e| fmt(format!("not valid JSON: {e}")))?;
    if v.get("fileType").and_then(|t| t.as_str()) != Some("Plan") {
        return Err(fmt(
            "not a QGroundControl plan (fileType is not \"Plan\")".into()
        ));
    }
    let mission = v
        .get("mission")
        .ok_or_else(|| fmt("no \"mission\" object".into()))?;
    let home = match mission
        .get("plannedHomePosition")
        .and_then(|h| h.as_array())
    {
        Some(h) if h.len() >= 3 => {
            let n = |k: usize| h[k].as_f64().unwrap_or(f64::NAN);
            let (lat, lon, alt) = (n(0), n(1), n(2));
            if !(lat.abs() <= 90.0 && lon.abs() <= 180.0 && alt.is_finite()) {
                return Err(bad(
                    file,
                    "mission.plannedHomePosition",
                    "out of range or not numbers".into(),
                ));
            }
            Some(GeoPoint {
                lat_deg: lat,
                lon_deg: lon,
                alt_amsl_m: alt,
            })
        }
        _ => None,
    };
    let list = mission
        .get("items")
        .and_then(|i| i.as_array())
        .ok_or_else(|| fmt("no \"mission.items\" array".into()))?;
    let mut items = Vec::new();
    let mut skipped = Vec::new();
    for (k, it) in list.iter().enumerate() {
        let origin = format!("mission.items[{k}]");
        match it.get("type").and_then(|t| t.as_str()) {
            Some("SimpleItem") => push(
                &plan_simple(it, origin, file)?,
                file,
                &mut items,
                &mut skipped,
            )?,
            Some("ComplexItem") => {
                // Survey and corridor scan store the simple items QGroundControl flies
                // (`TransectStyleComplexItem.Items`, camera triggering included).
                let kind = it
                    .get("complexItemType")
                    .and_then(|t| t.as_str())
                    .unwrap_or("?");
                let inner = it
                    .get("TransectStyleComplexItem")
                    .and_then(|t| t.get("Items"))
                    .and_then(|i| i.as_array())
                    .filter(|i| !i.is_empty())
                    .ok_or_else(|| {
                        bad(
                            file,
                            &origin,
                            format!("complex item ({kind}) stores no mission items (TransectStyleComplexItem.Items): export the mission from QGroundControl as a .waypoints file, which expands it"),
                        )
                    })?;
                for (j, sub) in inner.iter().enumerate() {
                    let o = format!("{origin}.TransectStyleComplexItem.Items[{j}]");
                    push(&plan_simple(sub, o, file)?, file, &mut items, &mut skipped)?;
                }
            }
            other => return Err(bad(file, &origin, format!("unknown item type {other:?}"))),
        }
    }
    if items.is_empty() && skipped.is_empty() {
        return Err(fmt("the plan has no mission items".into()));
    }
    Ok(Mission {
        file: file.to_owned(),
        home,
        items,
        skipped,
    })
}

/// A .plan SimpleItem in either of the forms QGroundControl writes and reads: `params` of
/// 7 (param1-4, latitude, longitude, altitude), or `coordinate` [latitude, longitude,
/// altitude] with `params` of 4 (the plan format's version 1 items). QGroundControl
/// writes NaN as null.
fn plan_simple(it: &serde_json::Value, origin: String, file: &Path) -> Result<Raw, MissionError> {
    let command =
        it.get("command")
            .and_then(|c| c.as_u64())
            .ok_or_else(|| bad(file, &origin, "no integer \"command\"".into()))? as u32;
    let frame = it
        .get("frame")
        .and_then(|c| c.as_u64())
        .ok_or_else(|| bad(file, &origin, "no integer \"frame\"".into()))? as u32;
    let number = |p: &serde_json::Value, what: &str| -> Result<f64, MissionError> {
        if p.is_null() {
            Ok(f64::NAN)
        } else {
            p.as_f64()
                .ok_or_else(|| bad(file, &origin, format!("{what} is not a number")))
        }
    };
    let ps = it.get("params").and_then(|p| p.as_array());
    let coordinate = it.get("coordinate").and_then(|c| c.as_array());
    let mut params = [0.0; 7];
    match (ps, coordinate) {
        (Some(ps), None) if ps.len() == 7 => {
            for (j, p) in ps.iter().enumerate() {
                params[j] = number(p, &format!("params[{j}]"))?;
            }
        }
        (Some(ps), Some(c)) if ps.len() == 4 && c.len() == 3 => {
            for (j, p) in ps.iter().enumerate() {
                params[j] = number(p, &format!("params[{j}]"))?;
            }
            for (j, p) in c.iter().enumerate() {
                params[4 + j] = number(p, &format!("coordinate[{j}]"))?;
            }
        }
        _ => {
            return Err(bad(
                file,
                &origin,
                "expected \"params\" of 7 numbers, or \"coordinate\" of 3 with \"params\" of 4"
                    .into(),
            ))
        }
    }
    Ok(Raw {
        command,
        frame,
        params,
        origin,
    })
}

/// One raw item as the mission protocol carries it (MISSION_ITEM_INT with the position
/// already in degrees, or MISSION_ITEM).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RawItem {
    pub command: u32,
    pub frame: u32,
    /// param1..4, x (lat deg or north m), y (lon deg or east m), z.
    pub params: [f64; 7],
}

/// A mission downloaded from a vehicle (`source` names it in errors, e.g.
/// "vehicle tcp:127.0.0.1:5760"); items are given after home. Unsupported commands are
/// refused, as by [`load`].
pub fn from_items(
    items: &[RawItem],
    home: Option<GeoPoint>,
    source: &str,
) -> Result<Mission, MissionError> {
    from_items_skipping(items, home, source)?.refuse_skipped()
}

/// [`from_items`], with unsupported commands left out and listed in [`Mission::skipped`].
pub fn from_items_skipping(
    items: &[RawItem],
    home: Option<GeoPoint>,
    source: &str,
) -> Result<Mission, MissionError> {
    let file = PathBuf::from(source);
    let mut out = Vec::with_capacity(items.len());
    let mut skipped = Vec::new();
    for (i, it) in items.iter().enumerate() {
        let raw = Raw {
            command: it.command,
            frame: it.frame,
            params: it.params,
            origin: format!("item {}", i + 1),
        };
        push(&raw, &file, &mut out, &mut skipped)?;
    }
    if out.is_empty() && skipped.is_empty() {
        return Err(MissionError::Format {
            file,
            message: "the vehicle has no mission items after home".into(),
        });
    }
    Ok(Mission {
        file,
        home,
        items: out,
        skipped,
    })
}

#[cfg(test)]
mod tests;
