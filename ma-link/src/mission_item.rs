//! Mission items in both wire forms. MISSION_ITEM_INT carries latitude and longitude as
//! degrees * 1e7 (global frames) and local positions as metres * 1e4; the deprecated float
//! MISSION_ITEM carries them as plain numbers. Vehicles still send either (ArduPilot
//! answers a MISSION_REQUEST with MISSION_ITEM), so both ends convert, the same way.

// MISSION_ITEM and its frames are deprecated in MAVLink but still on the wire.
#![allow(deprecated)]

use mavlink::dialects::ardupilotmega::{MavFrame, MISSION_ITEM_DATA, MISSION_ITEM_INT_DATA};

/// Frames whose x/y are latitude/longitude.
pub fn frame_is_global(f: MavFrame) -> bool {
    use MavFrame::*;
    matches!(
        f,
        MAV_FRAME_GLOBAL
            | MAV_FRAME_GLOBAL_INT
            | MAV_FRAME_GLOBAL_RELATIVE_ALT
            | MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
            | MAV_FRAME_GLOBAL_TERRAIN_ALT
            | MAV_FRAME_GLOBAL_TERRAIN_ALT_INT
    )
}

/// A float MISSION_ITEM as the integer form (degrees * 1e7 for global frames, as
/// ArduPilot's `AP_Mission::convert_MISSION_ITEM_to_MISSION_ITEM_INT`; other frames'
/// x/y as integers). Out-of-range and non-finite coordinates stay out of range
/// (saturating), so that the receiver's validation reports them.
pub fn item_from_float(m: &MISSION_ITEM_DATA) -> MISSION_ITEM_INT_DATA {
    let global = frame_is_global(m.frame);
    let to_int = |v: f32, limit: f64| -> i32 {
        if !v.is_finite() {
            i32::MAX
        } else if global {
            let x = (v as f64 * 1e7).round();
            x.clamp(-limit * 1e7 * 2.0, limit * 1e7 * 2.0) as i32
        } else {
            v as i32
        }
    };
    MISSION_ITEM_INT_DATA {
        param1: m.param1,
        param2: m.param2,
        param3: m.param3,
        param4: m.param4,
        x: to_int(m.x, 90.0),
        y: to_int(m.y, 180.0),
        z: m.z,
        seq: m.seq,
        command: m.command,
        target_system: m.target_system,
        target_component: m.target_component,
        frame: m.frame,
        current: m.current,
        autocontinue: m.autocontinue,
        mission_type: m.mission_type,
    }
}

/// An integer MISSION_ITEM_INT as the float form, `_INT` frames named without the suffix.
pub fn item_to_float(m: &MISSION_ITEM_INT_DATA) -> MISSION_ITEM_DATA {
    let global = frame_is_global(m.frame);
    let f = |v: i32| {
        if global {
            (v as f64 / 1e7) as f32
        } else {
            v as f32
        }
    };
    let frame = match m.frame {
        MavFrame::MAV_FRAME_GLOBAL_INT => MavFrame::MAV_FRAME_GLOBAL,
        MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT => MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
        MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT_INT => MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT,
        other => other,
    };
    MISSION_ITEM_DATA {
        param1: m.param1,
        param2: m.param2,
        param3: m.param3,
        param4: m.param4,
        x: f(m.x),
        y: f(m.y),
        z: m.z,
        seq: m.seq,
        command: m.command,
        target_system: m.target_system,
        target_component: m.target_component,
        frame,
        current: m.current,
        autocontinue: m.autocontinue,
        mission_type: m.mission_type,
    }
}

/// A downloaded MISSION_ITEM_INT as the `missions` crate's item: global positions in
/// degrees, local ones (LOCAL_NED, MISSION) in metres (x, y are metres * 1e4 on the wire).
pub fn raw_item(i: &MISSION_ITEM_INT_DATA) -> missions::RawItem {
    let local = matches!(
        i.frame,
        MavFrame::MAV_FRAME_LOCAL_NED | MavFrame::MAV_FRAME_MISSION
    );
    let scale = if local { 1e-4 } else { 1e-7 };
    let p = [i.param1, i.param2, i.param3, i.param4];
    raw(
        i.command as u32,
        i.frame as u32,
        p,
        i.x as f64 * scale,
        i.y as f64 * scale,
        i.z,
    )
}

/// A downloaded float MISSION_ITEM as the `missions` crate's item (x, y as sent).
pub fn raw_item_from_float(i: &MISSION_ITEM_DATA) -> missions::RawItem {
    let p = [i.param1, i.param2, i.param3, i.param4];
    raw(
        i.command as u32,
        i.frame as u32,
        p,
        i.x as f64,
        i.y as f64,
        i.z,
    )
}

fn raw(command: u32, frame: u32, p: [f32; 4], x: f64, y: f64, z: f32) -> missions::RawItem {
    missions::RawItem {
        command,
        frame,
        params: [
            p[0] as f64,
            p[1] as f64,
            p[2] as f64,
            p[3] as f64,
            x,
            y,
            z as f64,
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_forms_convert_as_ardupilot_does() {
        let f = MISSION_ITEM_DATA {
            x: -35.363_26,
            y: 149.165_24,
            z: 10.0,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
            ..Default::default()
        };
        let i = item_from_float(&f);
        // f32 holds degrees to about 4e-6 (0.4 m, why the integer form exists).
        assert!(
            (i.x + 353_632_600).abs() < 40 && (i.y - 1_491_652_400).abs() < 40,
            "{i:?}"
        );
        let back = item_to_float(&i);
        assert!((back.x - f.x).abs() < 1e-5 && (back.y - f.y).abs() < 1e-5);
        let r = raw_item(&i);
        assert!((r.params[4] + 35.363_26).abs() < 5e-6 && r.params[6] == 10.0);
        let nan = item_from_float(&MISSION_ITEM_DATA {
            x: f32::NAN,
            frame: MavFrame::MAV_FRAME_GLOBAL,
            ..Default::default()
        });
        assert_eq!(nan.x, i32::MAX); // out of range: refused by validation, not read as 0
        let local = raw_item(&MISSION_ITEM_INT_DATA {
            x: 25_000,
            frame: MavFrame::MAV_FRAME_LOCAL_NED,
            ..Default::default()
        });
        assert_eq!(local.params[4], 2.5);
    }
}
