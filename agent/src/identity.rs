//! Which vehicle this is, and whether a library was characterized on it (issue 24). A
//! library is a measurement of one vehicle's response to the velocity set-points: flown on
//! another autopilot, every prediction is off (the bundled simulator's tables on
//! ArduPilot's SITL: 1.3-8x) and the last-metre policy can cycle. So a characterized
//! library records what the vehicle reported (`[meta.identity]`): its HEARTBEAT's
//! autopilot and type, its firmware (AUTOPILOT_VERSION: version, git hash, uid) and the
//! parameters that shape its GUIDED velocity response ([`RESPONSE_PARAMS`]). `fly` reads
//! the same from the vehicle it meets, takes the built-in library that matches when no
//! `--library` is given, and warns before take-off when the library it flies was
//! characterized on another vehicle.

use crate::link::Link;
use mavlink::dialects::ardupilotmega::{MavMessage, PARAM_REQUEST_READ_DATA};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::time::Duration;

/// ArduCopter parameters that shape the response to GUIDED velocity set-points: the frame,
/// the lean-angle limit (top acceleration), the yaw-rate limit and the acceleration limit
/// the guided velocity controller shapes its targets with.
pub const RESPONSE_PARAMS: [&str; 4] =
    ["FRAME_CLASS", "ANGLE_MAX", "ATC_RATE_Y_MAX", "WPNAV_ACCEL"];

/// What a vehicle says it is.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Identity {
    /// HEARTBEAT autopilot and type, as MAVLink names them (e.g. "MAV_AUTOPILOT_ARDUPILOTMEGA").
    pub autopilot: String,
    pub mav_type: String,
    /// AUTOPILOT_VERSION: "MAJOR.MINOR.PATCH-TYPE GITHASH", and its uid in hex.
    pub firmware: String,
    pub uid: String,
    /// [`RESPONSE_PARAMS`] the vehicle has, in ArduPilot's units.
    pub params: BTreeMap<String, f64>,
}

impl Identity {
    /// The identity a library records, if it records one (`[meta.identity]`).
    pub fn of_library(lib: &automaton::Library) -> Option<Identity> {
        let v = lib.meta.extra.get("identity")?;
        v.clone().try_into().ok()
    }

    /// Where `seen` differs from this recorded identity, in words (empty: the same vehicle).
    pub fn differences(&self, seen: &Identity) -> Vec<String> {
        let mut out = Vec::new();
        for (what, a, b) in [
            ("autopilot", &self.autopilot, &seen.autopilot),
            ("type", &self.mav_type, &seen.mav_type),
            ("firmware", &self.firmware, &seen.firmware),
            ("uid", &self.uid, &seen.uid),
        ] {
            if a != b {
                out.push(format!("{what} {b} (library: {a})"));
            }
        }
        for (name, &v) in &self.params {
            match seen.params.get(name) {
                Some(&w) if (w - v).abs() <= 1e-6 * v.abs().max(1.0) => {}
                Some(w) => out.push(format!("{name} = {w} (library: {v})")),
                None => out.push(format!("{name} not reported (library: {v})")),
            }
        }
        out
    }

    /// As a `[meta.identity]` TOML table.
    pub fn to_toml(&self) -> toml::Value {
        toml::Value::try_from(self).expect("an identity serializes")
    }
}

/// The built-in library characterized on this vehicle, if one was.
pub fn matching_builtin(seen: &Identity) -> Option<cost_tables::defaults::Builtin> {
    use cost_tables::defaults::Builtin;
    [Builtin::Envelope, Builtin::ArduPilotHeli, Builtin::Paper]
        .into_iter()
        .find(|b| {
            b.load()
                .ok()
                .and_then(|lib| Identity::of_library(&lib))
                .is_some_and(|rec| rec.differences(seen).is_empty())
        })
}

/// Firmware as [`Identity::firmware`] writes it.
fn firmware(v: &mavlink::dialects::ardupilotmega::AUTOPILOT_VERSION_DATA) -> (String, String) {
    let fw = v.flight_sw_version;
    let kind = match fw & 0xff {
        0 => "dev",
        64 => "alpha",
        128 => "beta",
        192 => "rc",
        255 => "official",
        _ => "other",
    };
    let hash: String = v
        .flight_custom_version
        .iter()
        .take_while(|&&b| b != 0)
        .map(|&b| b as char)
        .collect();
    let text = format!(
        "{}.{}.{}-{kind} {hash}",
        fw >> 24,
        (fw >> 16) & 0xff,
        (fw >> 8) & 0xff
    );
    (text.trim_end().to_owned(), format!("{:#x}", v.uid))
}

/// Reads the vehicle's identity: its HEARTBEAT (already heard), AUTOPILOT_VERSION and
/// [`RESPONSE_PARAMS`], each asked for a few times within `timeout` (a lossy link, a
/// vehicle still booting). What does not come is left empty.
pub async fn read(link: &Link, timeout: Duration) -> Identity {
    let deadline = tokio::time::Instant::now() + timeout;
    let mut next_ask = tokio::time::Instant::now();
    loop {
        let done = link.read(|s| {
            s.autopilot_version().is_some() && RESPONSE_PARAMS.iter().all(|p| s.param(p).is_some())
        });
        let now = tokio::time::Instant::now();
        if done || now >= deadline {
            break;
        }
        if now >= next_ask {
            let _ = link
                .request_message(ma_link::message_id::AUTOPILOT_VERSION)
                .await;
            for name in RESPONSE_PARAMS {
                let _ = link
                    .send(&MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
                        param_index: -1,
                        target_system: link.target(),
                        target_component: 1,
                        param_id: name.into(),
                    }))
                    .await;
            }
            next_ask = now + Duration::from_millis(700);
        }
        link.next_message(next_ask.min(deadline) - now).await;
    }
    link.read(|s| {
        let (firmware, uid) = s.autopilot_version().map(firmware).unwrap_or_default();
        Identity {
            autopilot: s
                .heartbeat()
                .map(|h| format!("{:?}", h.autopilot))
                .unwrap_or_default(),
            mav_type: s
                .heartbeat()
                .map(|h| format!("{:?}", h.mavtype))
                .unwrap_or_default(),
            firmware,
            uid,
            params: RESPONSE_PARAMS
                .iter()
                .filter_map(|&n| s.param(n).map(|v| (n.to_owned(), v as f64)))
                .collect(),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ardupilot_sitl() -> Identity {
        Identity {
            autopilot: "MAV_AUTOPILOT_ARDUPILOTMEGA".into(),
            mav_type: "MAV_TYPE_HELICOPTER".into(),
            firmware: "4.7.0-dev 90700977".into(),
            uid: "0x0".into(),
            params: [
                ("ANGLE_MAX", 3000.0),
                ("ATC_RATE_Y_MAX", 0.0),
                ("FRAME_CLASS", 6.0),
                ("WPNAV_ACCEL", 250.0),
            ]
            .iter()
            .map(|&(n, v)| (n.to_owned(), v))
            .collect(),
        }
    }

    #[test]
    fn the_same_vehicle_matches_and_another_says_how_it_differs() {
        let a = ardupilot_sitl();
        assert!(a.differences(&a.clone()).is_empty());
        let mut b = a.clone();
        b.firmware = "4.6.0-official".into();
        b.params.insert("ATC_RATE_Y_MAX".into(), 90.0);
        b.params.remove("WPNAV_ACCEL");
        let d = a.differences(&b);
        assert_eq!(d.len(), 3, "{d:?}");
        assert!(d.iter().any(|l| l.contains("ATC_RATE_Y_MAX = 90")));
        assert!(d.iter().any(|l| l.contains("WPNAV_ACCEL not reported")));
    }

    #[test]
    fn the_built_in_libraries_record_their_vehicles() {
        use cost_tables::defaults::Builtin;
        let sitl = Identity::of_library(&Builtin::ArduPilotHeli.load().unwrap()).expect("recorded");
        assert!(sitl.differences(&ardupilot_sitl()).is_empty(), "{sitl:?}");
        let xcell = Identity::of_library(&Builtin::Envelope.load().unwrap()).expect("recorded");
        assert!(!xcell.differences(&sitl).is_empty());
    }
}
