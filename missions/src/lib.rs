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

pub mod command;
pub mod sequence;
use command::interpret;
pub use command::{Command, PAYLOAD_COMMANDS};
pub use sequence::{sequence, Sequence, Step};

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

/// One mission item and where it was read.
#[derive(Clone, Debug, PartialEq)]
pub struct Item {
    pub command: Command,
    pub position: Position,
    /// The item's number in the mission as the vehicle numbers it (MISSION_CURRENT, the
    /// target of DO_JUMP): home is 0, the first item after it 1. A WPL file's INDEX; a
    /// plan's position in its items, complex items expanded; the protocol's seq.
    pub seq: u32,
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
    pub seq: u32,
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
const FLOWN: &str = "navigation 16-22, 31, 82 (as a pass-through waypoint), 93; conditions 112, 114, 115; DO_JUMP 177, DO_CHANGE_SPEED 178, DO_SET_HOME 179, DO_LAND_START 189 and the camera, mount, servo, relay, ROI and gripper commands (sent to the autopilot)";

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
pub(crate) struct Raw {
    pub(crate) command: u32,
    pub(crate) frame: u32,
    pub(crate) params: [f64; 7],
    pub(crate) seq: u32,
    pub(crate) origin: String,
}

pub(crate) fn bad(file: &Path, origin: &str, message: String) -> MissionError {
    MissionError::Bad {
        file: file.to_owned(),
        origin: origin.to_owned(),
        message,
    }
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
            seq: raw.seq,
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
                seq: index,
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
    // QGroundControl numbers the items as it uploads them, home 0, complex items
    // expanded; a DO_JUMP's param1 names its target by `doJumpId`.
    let mut seq = 0u32;
    let mut jump_ids = std::collections::HashMap::new();
    let mut number = |it: &serde_json::Value| {
        seq += 1;
        if let Some(id) = it.get("doJumpId").and_then(|i| i.as_u64()) {
            jump_ids.insert(id, seq);
        }
        seq
    };
    for (k, it) in list.iter().enumerate() {
        let origin = format!("mission.items[{k}]");
        match it.get("type").and_then(|t| t.as_str()) {
            Some("SimpleItem") => push(
                &plan_simple(it, number(it), origin, file)?,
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
                    push(
                        &plan_simple(sub, number(sub), o, file)?,
                        file,
                        &mut items,
                        &mut skipped,
                    )?;
                }
            }
            other => return Err(bad(file, &origin, format!("unknown item type {other:?}"))),
        }
    }
    if items.is_empty() && skipped.is_empty() {
        return Err(fmt("the plan has no mission items".into()));
    }
    for it in &mut items {
        if let Command::Jump { target_seq, .. } = &mut it.command {
            *target_seq = *jump_ids.get(&(*target_seq as u64)).ok_or_else(|| {
                bad(
                    file,
                    &it.origin,
                    format!("DO_JUMP to doJumpId {target_seq}, which no item has"),
                )
            })?;
        }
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
fn plan_simple(
    it: &serde_json::Value,
    seq: u32,
    origin: String,
    file: &Path,
) -> Result<Raw, MissionError> {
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
        seq,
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
/// "vehicle tcp:127.0.0.1:5760"); items are given after home, the first of them numbered
/// `first_seq` by the vehicle (1 on ArduPilot, whose seq 0 is home). Unsupported commands
/// are refused, as by [`load`].
pub fn from_items(
    items: &[RawItem],
    first_seq: u32,
    home: Option<GeoPoint>,
    source: &str,
) -> Result<Mission, MissionError> {
    from_items_skipping(items, first_seq, home, source)?.refuse_skipped()
}

/// [`from_items`], with unsupported commands left out and listed in [`Mission::skipped`].
pub fn from_items_skipping(
    items: &[RawItem],
    first_seq: u32,
    home: Option<GeoPoint>,
    source: &str,
) -> Result<Mission, MissionError> {
    let file = PathBuf::from(source);
    let mut out = Vec::with_capacity(items.len());
    let mut skipped = Vec::new();
    for (i, it) in items.iter().enumerate() {
        let seq = first_seq + i as u32;
        let raw = Raw {
            command: it.command,
            frame: it.frame,
            params: it.params,
            seq,
            origin: format!("item {seq}"),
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
