//! Fuzzing (issue 15, item 4) on stable Rust, seeded: hostile MAVLink into the simulated
//! vehicle and into the agent's state and set-point path, and mutated mission files,
//! library TOML and table files into their parsers. Every input must give a result or a
//! clear error, never a panic; the vehicle must stay alive and answering; no non-finite
//! set-point may leave the agent.
//!
//! CI runs a short budget. The full run (issue 15: 10^7 frames, 10^5 files):
//!
//! ```sh
//! MA_FUZZ_FRAMES=10000000 MA_FUZZ_FILES=100000 cargo test --release -p agent --test fuzz -- --nocapture
//! ```
//! `MA_FUZZ_SEED` replays another seed.

use agent::link::{absorb, Signals, VehicleState};
use agent::telemetry::SetpointLimits;
use mavlink::dialects::ardupilotmega::{MavMessage, HEARTBEAT_DATA};
use mavlink::{MavHeader, MavlinkVersion, Message};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use simulator::vehicle::telemetry::LinkStreams;
use simulator::vehicle::{Peer, Vehicle, VehicleConfig};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::sync::Mutex;

fn budget(var: &str, default: u64) -> u64 {
    std::env::var(var)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn seed() -> u64 {
    budget("MA_FUZZ_SEED", 1)
}

/// Message ids of the dialect (those the crate can build a default message for).
fn message_ids() -> Vec<u32> {
    (0..=u16::MAX as u32)
        .filter(|&id| MavMessage::default_message_from_id(id).is_some())
        .collect()
}

/// Payload bytes that are mostly extreme: NaN, inf, huge, zero, all ones, random.
fn hostile_payload(rng: &mut Pcg64Mcg, len: usize) -> Vec<u8> {
    let mut p = vec![0u8; len];
    let mut i = 0;
    while i < len {
        let pick: u8 = rng.random_range(0..6);
        let word: [u8; 4] = match pick {
            0 => f32::NAN.to_le_bytes(),
            1 => f32::INFINITY.to_le_bytes(),
            2 => (-1e30f32).to_le_bytes(),
            3 => [0xff; 4],
            4 => [0; 4],
            _ => rng.random(),
        };
        for b in word {
            if i < len {
                p[i] = b;
                i += 1;
            }
        }
    }
    p
}

/// One hostile input: a message with random or extreme fields of a random id, parsed from
/// a payload of random length (short payloads are zero-extended, as on the wire), or a
/// byte stream (random bytes; a valid frame truncated, bit-flipped or with a wrong CRC)
/// through the crate's reader.
fn next_messages(rng: &mut Pcg64Mcg, ids: &[u32], out: &mut Vec<(MavHeader, MavMessage)>) {
    out.clear();
    let header = MavHeader {
        system_id: rng.random_range(0..=255),
        component_id: rng.random(),
        sequence: rng.random(),
    };
    match rng.random_range(0..4) {
        0 | 1 => {
            let id = ids[rng.random_range(0..ids.len())];
            let len = rng.random_range(0..=255);
            let payload = hostile_payload(rng, len);
            if let Ok(m) = MavMessage::parse(MavlinkVersion::V2, id, &payload) {
                out.push((header, m));
            }
        }
        _ => {
            let mut bytes = Vec::with_capacity(300);
            let id = ids[rng.random_range(0..ids.len())];
            let len = rng.random_range(0..=255);
            let payload = hostile_payload(rng, len);
            if let Ok(m) = MavMessage::parse(MavlinkVersion::V2, id, &payload) {
                let _ = mavlink::write_versioned_msg(&mut bytes, MavlinkVersion::V2, header, &m);
            }
            match rng.random_range(0..4) {
                0 => bytes.truncate(rng.random_range(0..=bytes.len())),
                1 if !bytes.is_empty() => {
                    let i = rng.random_range(0..bytes.len());
                    bytes[i] ^= 1 << rng.random_range(0..8);
                }
                2 => {
                    let n = rng.random_range(0..64);
                    bytes.extend((0..n).map(|_| rng.random::<u8>()));
                }
                _ => {
                    bytes = (0..rng.random_range(0..300))
                        .map(|_| rng.random())
                        .collect();
                    if rng.random_bool(0.5) && !bytes.is_empty() {
                        bytes[0] = 0xfd; // a v2 start byte in front of garbage
                    }
                }
            }
            let mut r = mavlink::MavlinkReader::new(&bytes[..]);
            for _ in 0..8 {
                match r.read_any_message::<MavMessage>() {
                    Ok(hm) => out.push(hm),
                    Err(mavlink::error::MessageReadError::Io(_)) => break,
                    Err(_) => continue,
                }
            }
        }
    }
}

/// Names of the vehicle's parameters a hostile peer writes. Left out: the ones that decide
/// who may talk to the vehicle (MAV_SYSID, MAV_GCS_SYSID, MAV_OPTIONS). ArduPilot takes
/// those from any unsigned peer too (measured on its SITL), and closing that is what
/// signing is for; the end check below addresses the vehicle as a ground station would.
const HOSTILE_PARAMS: [&str; 15] = [
    "FRAME_CLASS",
    "ARMING_CHECK",
    "DISARM_DELAY",
    "GUID_TIMEOUT",
    "RC_OVERRIDE_TIME",
    "H_RSC_RUNUP_TIME",
    "WPNAV_SPEED",
    "WPNAV_SPEED_UP",
    "WPNAV_SPEED_DN",
    "WPNAV_RADIUS",
    "WPNAV_ACCEL",
    "LAND_SPEED",
    "RTL_ALT",
    "ANGLE_MAX",
    "ATC_RATE_Y_MAX",
];

/// One state-changing message of the kinds a peer on the radio could use to take the
/// vehicle from its operator (issue 28): SETUP_SIGNING with a random key (sometimes all
/// zero, to turn signing off), reboot and calibration commands, parameter writes; to us,
/// to everyone or to another system.
fn state_changing(rng: &mut Pcg64Mcg) -> MavMessage {
    use mavlink::dialects::ardupilotmega::*;
    let target_system = [0u8, 1, 1, 1, 7][rng.random_range(0..5)];
    match rng.random_range(0..4) {
        0 => MavMessage::SETUP_SIGNING(SETUP_SIGNING_DATA {
            initial_timestamp: if rng.random_bool(0.2) {
                0
            } else {
                rng.random()
            },
            target_system,
            target_component: rng.random(),
            secret_key: if rng.random_bool(0.2) {
                [0; 32]
            } else {
                rng.random()
            },
        }),
        1 | 2 => MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            target_system,
            target_component: 1,
            command: if rng.random_bool(0.5) {
                MavCmd::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN
            } else {
                MavCmd::MAV_CMD_PREFLIGHT_CALIBRATION
            },
            confirmation: 0,
            param1: rng.random_range(0..4) as f32,
            param2: rng.random_range(0..4) as f32,
            param3: rng.random_range(0..2) as f32,
            param4: 0.0,
            param5: 0.0,
            param6: 0.0,
            param7: 0.0,
        }),
        _ => MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: [
                f32::NAN,
                -1e30,
                0.0,
                1.0,
                1e9,
                rng.random_range(-10.0..3000.0),
            ][rng.random_range(0..6)],
            target_system,
            target_component: 1,
            param_id: HOSTILE_PARAMS[rng.random_range(0..HOSTILE_PARAMS.len())].into(),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        }),
    }
}

/// A vehicle in flight: airborne in GUIDED at 3 m/s, 20 m up, so that hostile set-points
/// and commands meet a flying vehicle.
fn vehicle_in_flight() -> Vehicle {
    Vehicle::new(VehicleConfig {
        airborne: Some(simulator::vehicle::Airborne {
            north_m: 0.0,
            east_m: 0.0,
            alt_m: 20.0,
            heading_deg: 0.0,
            speed_m_s: 3.0,
        }),
        ..VehicleConfig::default()
    })
}

/// The real ground station on its own link (2, system 255, unsigned): does the vehicle
/// answer its PARAM_REQUEST_READ and its COMMAND_LONG (REQUEST_MESSAGE), and send it a
/// HEARTBEAT? With a key installed (`signing`), its unsigned frames would be dropped by
/// the link, as `simulator::link` does. Returns (param answered, command answered,
/// heartbeat sent).
fn ground_station_answered(
    vehicle: &mut Vehicle,
    streams: &mut LinkStreams,
    signing: Option<[u8; 32]>,
) -> (bool, bool, bool) {
    use mavlink::dialects::ardupilotmega::{MavCmd, COMMAND_LONG_DATA, PARAM_REQUEST_READ_DATA};
    let _ = vehicle.drain();
    let gcs = Peer {
        link: 2,
        system: 255,
        component: 190,
    };
    // Addressed as a ground station does: to the system id of the vehicle's HEARTBEAT.
    let sysid = vehicle.cfg.system_id;
    let read = MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
        param_index: -1,
        target_system: sysid,
        target_component: 1,
        param_id: "ARMING_CHECK".into(),
    });
    let command = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        target_system: sysid,
        target_component: 1,
        command: MavCmd::MAV_CMD_REQUEST_MESSAGE,
        param1: 148.0, // AUTOPILOT_VERSION
        ..Default::default()
    });
    if signing.is_none() {
        vehicle.handle(gcs, &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()));
        vehicle.handle(gcs, &read);
        vehicle.handle(gcs, &command);
    }
    let mut out = vehicle.drain();
    for _ in 0..200 {
        vehicle.step();
        out.extend(vehicle.drain());
        out.extend(vehicle.telemetry(streams));
    }
    let to_gcs = |f: &dyn Fn(&MavMessage) -> bool| {
        out.iter()
            .any(|o| o.link.is_none_or(|l| l == 2) && f(&o.msg))
    };
    (
        to_gcs(
            &|m| matches!(m, MavMessage::PARAM_VALUE(p) if p.param_id.to_str().is_ok_and(|n| n == "ARMING_CHECK")),
        ),
        to_gcs(
            &|m| matches!(m, MavMessage::COMMAND_ACK(a) if a.command == MavCmd::MAV_CMD_REQUEST_MESSAGE),
        ),
        to_gcs(&|m| matches!(m, MavMessage::HEARTBEAT(_))),
    )
}

/// Hostile frames into a flying vehicle and into the agent's state: no panic, no
/// non-finite set-point, and (issue 28) no peer locks the operator out in flight. Among
/// the frames, 5 % are state-changing ([`state_changing`]: SETUP_SIGNING, reboot,
/// calibration, parameter writes). Every [`CHECK_EVERY`] frames, while the vehicle is
/// armed, the ground station on its own link must be answered. A hostile peer can bring
/// an unsigned vehicle down (mode changes, set-points; ArduPilot too, which is what
/// signing is for); once it is disarmed on the ground a SETUP_SIGNING is legitimately
/// taken, so the flight ends there and a fresh vehicle flies the next frames (counted).
#[test]
fn hostile_frames_leave_vehicle_and_agent_alive_and_finite() {
    const CHECK_EVERY: u64 = 100_000;
    let frames = budget("MA_FUZZ_FRAMES", 200_000);
    let mut rng = Pcg64Mcg::seed_from_u64(seed());
    let ids = message_ids();
    let mut vehicle = vehicle_in_flight();
    let mut streams = LinkStreams::default();
    streams.open(1);
    streams.open(2);
    let state = Mutex::new(VehicleState::default());
    let (signals, _ticks, _events) = Signals::new();
    let limits = SetpointLimits::default();
    let mut batch = Vec::new();
    let (mut crashes, mut messages, mut non_finite) = (0u64, 0u64, 0u64);
    // The link's signing as `simulator::link` applies SETUP_SIGNING (one key, every link).
    let mut signing: Option<[u8; 32]> = None;
    let (mut signing_requests, mut signing_changes_while_armed) = (0u64, 0u64);
    let (mut flights, mut checks, mut unanswered) = (1u64, 0u64, Vec::new());
    let t0 = std::time::Instant::now();
    for k in 0..frames {
        next_messages(&mut rng, &ids, &mut batch);
        if rng.random_bool(0.05) {
            let h = MavHeader {
                system_id: rng.random_range(1..=254),
                component_id: rng.random(),
                sequence: 0,
            };
            batch.push((h, state_changing(&mut rng)));
        }
        for (h, m) in batch.drain(..) {
            messages += 1;
            if let MavMessage::SETUP_SIGNING(s) = &m {
                signing_requests += 1;
                let armed = vehicle.armed;
                let peer = Peer {
                    link: 1,
                    system: h.system_id as u8,
                    component: h.component_id,
                };
                if let Some(change) = vehicle.setup_signing(peer, s) {
                    signing_changes_while_armed += armed as u64;
                    signing = match change {
                        simulator::vehicle::SigningChange::Key(k) => Some(k),
                        simulator::vehicle::SigningChange::Off => None,
                    };
                }
                continue;
            }
            let peer = Peer {
                link: 1,
                system: h.system_id as u8,
                component: h.component_id,
            };
            let ok = catch_unwind(AssertUnwindSafe(|| {
                if !vehicle.handle_stream_request(streams.get_mut(1).expect("opened"), peer, &m) {
                    vehicle.handle(peer, &m);
                }
                absorb(&state, &signals, h, m.clone());
                let s = state.lock().expect("state lock");
                if let Some(e) = s.estimate() {
                    // A set-point made from whatever the link said, as the guidance would:
                    // the last gate must make it finite and inside the envelope.
                    let (sp, _) = limits.bound(e.u_m_s, e.v_m_s, -e.alt_m, e.r_rad_s);
                    sp.iter().all(|v| v.is_finite())
                } else {
                    true
                }
            }));
            match ok {
                Ok(true) => {}
                Ok(false) => non_finite += 1,
                Err(_) => crashes += 1,
            }
        }
        if k % 10 == 0 {
            let r = catch_unwind(AssertUnwindSafe(|| {
                vehicle.step();
                let _ = vehicle.drain();
                let _ = vehicle.telemetry(&mut streams);
            }));
            crashes += r.is_err() as u64;
        }
        if (k + 1) % CHECK_EVERY == 0 || k + 1 == frames {
            if vehicle.armed {
                checks += 1;
                let answered = ground_station_answered(&mut vehicle, &mut streams, signing);
                if answered != (true, true, true) {
                    unanswered.push((k + 1, answered));
                }
            } else {
                vehicle = vehicle_in_flight();
                // Its clock starts again at 0: so do the links' stream schedules.
                streams = LinkStreams::default();
                streams.open(1);
                streams.open(2);
                signing = None;
                flights += 1;
            }
        }
    }
    let s = state.lock().expect("state lock");
    println!(
        "fuzz frames: {frames} inputs, {messages} parsed messages, {crashes} panics, {non_finite} non-finite set-points, \
         {} samples rejected by the agent, {:.1} s (seed {})",
        s.rejected().total(),
        t0.elapsed().as_secs_f64(),
        seed()
    );
    println!(
        "fuzz frames: {flights} flights, {signing_requests} SETUP_SIGNING ({signing_changes_while_armed} taken while armed), \
         {checks} ground-station checks in flight, {} unanswered",
        unanswered.len()
    );
    assert_eq!(crashes, 0, "panics on hostile frames (seed {})", seed());
    assert_eq!(non_finite, 0, "non-finite set-points (seed {})", seed());
    assert!(messages > frames / 4, "the generator made too few messages");
    assert_eq!(
        signing_changes_while_armed,
        0,
        "a SETUP_SIGNING was taken while armed (seed {})",
        seed()
    );
    assert!(
        checks > 0,
        "no check found the vehicle armed (seed {})",
        seed()
    );
    assert!(
        unanswered.is_empty(),
        "the ground station was not answered in flight (frame, (param, command, heartbeat)): {unanswered:?} (seed {})",
        seed()
    );
}

/// A mutation of a file's bytes: bit flips, deleted/duplicated/inserted ranges, truncation,
/// or (for text) a number replaced by an extreme value.
fn mutate(rng: &mut Pcg64Mcg, original: &[u8], text: bool) -> Vec<u8> {
    let mut b = original.to_vec();
    for _ in 0..rng.random_range(1..=4) {
        if b.is_empty() {
            b.push(rng.random());
        }
        let i = rng.random_range(0..b.len());
        match rng.random_range(0..6) {
            0 => b[i] ^= 1 << rng.random_range(0..8),
            1 => {
                let j = (i + rng.random_range(0..64)).min(b.len());
                b.drain(i..j);
            }
            2 => {
                let j = (i + rng.random_range(0..64)).min(b.len());
                let dup = b[i..j].to_vec();
                b.splice(i..i, dup);
            }
            3 => b.truncate(i),
            4 => {
                let junk: Vec<u8> = (0..rng.random_range(1..16)).map(|_| rng.random()).collect();
                b.splice(i..i, junk);
            }
            _ if text => {
                // Replace the number under i (if any) by an extreme one.
                let is_num = |c: u8| c.is_ascii_digit() || c == b'.' || c == b'-' || c == b'e';
                if is_num(b[i]) {
                    let (mut lo, mut hi) = (i, i);
                    while lo > 0 && is_num(b[lo - 1]) {
                        lo -= 1;
                    }
                    while hi < b.len() && is_num(b[hi]) {
                        hi += 1;
                    }
                    let extreme = [
                        "nan",
                        "inf",
                        "-inf",
                        "1e309",
                        "-0",
                        "99999999999999999999",
                        "0",
                    ][rng.random_range(0..7)];
                    b.splice(lo..hi, extreme.bytes());
                }
            }
            _ => b[i] = rng.random(),
        }
    }
    b
}

#[test]
fn mutated_missions_libraries_and_tables_give_errors_not_panics() {
    let files = budget("MA_FUZZ_FILES", 2_000);
    let mut rng = Pcg64Mcg::seed_from_u64(seed() ^ 0x5eed);
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let missions: Vec<(String, Vec<u8>)> = [
        "missions/rectangle.waypoints",
        "missions/survey.waypoints",
        "missions/tests/fixtures/qgc-survey-area.plan",
        "missions/tests/fixtures/mavproxy-wp-save.waypoints",
    ]
    .iter()
    .map(|p| {
        (
            p.to_string(),
            std::fs::read(root.join(p)).expect("shipped file"),
        )
    })
    .collect();
    let library = std::fs::read(root.join("cost-tables/library/xcell.toml")).expect("library");
    let lib = automaton::Library::parse(
        std::str::from_utf8(&library).expect("utf-8"),
        Path::new("xcell.toml"),
    )
    .expect("library parses");
    // A small table of the paper library, solved here, saved to bytes.
    let grid = automaton::GridSpec::new(6.0, 1.0, 12, lib.trims.len(), 0.5, lib.max_speed_m_s());
    let (table, _) = cost_tables::bellman::solve(
        &lib,
        grid,
        automaton::PolicySpec::nominal(),
        automaton::SolverSettings::default(),
        &mut |_, _| {},
    )
    .expect("small table");
    let dir = std::env::temp_dir().join(format!("ma-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let table_path = dir.join("t.tbl");
    table.save(&table_path).expect("save");
    let table_bytes = std::fs::read(&table_path).expect("table bytes");
    let (mut crashes, mut accepted, mut refused) = (0u64, 0u64, 0u64);
    let t0 = std::time::Instant::now();
    for k in 0..files {
        let r = catch_unwind(AssertUnwindSafe(|| match k % 3 {
            0 => {
                let (name, bytes) = &missions[rng.random_range(0..missions.len())];
                let m = mutate(&mut rng, bytes, true);
                let text = String::from_utf8_lossy(&m);
                missions::parse(&text, Path::new(name)).is_ok()
            }
            1 => {
                let m = mutate(&mut rng, &library, true);
                let text = String::from_utf8_lossy(&m);
                automaton::Library::parse(&text, Path::new("xcell.toml")).is_ok()
            }
            _ => {
                let m = mutate(&mut rng, &table_bytes, false);
                automaton::CostTable::from_bytes(&m, Path::new("t.tbl")).is_ok()
            }
        }));
        match r {
            Ok(true) => accepted += 1,
            Ok(false) => refused += 1,
            Err(_) => crashes += 1,
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    println!(
        "fuzz files: {files} mutated files, {accepted} accepted, {refused} refused with an error, {crashes} panics, {:.1} s (seed {})",
        t0.elapsed().as_secs_f64(),
        seed()
    );
    assert_eq!(crashes, 0, "panics on mutated files (seed {})", seed());
    assert!(refused > files / 3, "the mutations should break most files");
}
