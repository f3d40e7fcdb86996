//! Golden tests: files written by the tools users have (MAVProxy `wp save`, QGroundControl).

use missions::{load, Command, Position};
use std::path::PathBuf;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

#[test]
fn mavproxy_wp_save_file() {
    // Written by MAVProxy 1.8.75 `wp save` after `wp list` from xcell-sim.
    let m = load(fixture("mavproxy-wp-save.waypoints")).unwrap();
    let home = m.home.unwrap();
    assert_eq!(
        (home.lat_deg, home.lon_deg, home.alt_amsl_m),
        (-35.363262, 149.165237, 584.0)
    );
    let got: Vec<(Command, Position)> = m.items.iter().map(|i| (i.command, i.position)).collect();
    let g = |lat, lon, alt| Position::Global {
        lat_deg: lat,
        lon_deg: lon,
        alt_m: alt,
        amsl: false,
    };
    assert_eq!(
        got,
        vec![
            (Command::Takeoff, Position::None { alt_m: 12.0 }),
            (
                Command::Waypoint {
                    hold_s: 3.0,
                    radius_m: Some(1.5)
                },
                g(-35.3631, 149.1654, 15.0)
            ),
            (
                Command::LoiterTime { time_s: 5.0 },
                g(-35.363, 149.1652, 15.0)
            ),
            (
                Command::Waypoint {
                    hold_s: 0.0,
                    radius_m: None
                },
                g(-35.36315, 149.1651, 12.0)
            ),
            (Command::ReturnToLaunch, Position::None { alt_m: 0.0 }),
        ]
    );
    assert_eq!(m.items[1].origin, "line 4");
}

#[test]
fn qgroundcontrol_plan_file() {
    let m = load(fixture("qgc-survey-area.plan")).unwrap();
    assert_eq!(m.home.unwrap().alt_amsl_m, 584.0);
    assert_eq!(m.items.len(), 4);
    // QGC writes the take-off with the home position; it flies where the vehicle is.
    assert_eq!(m.items[0].command, Command::Takeoff);
    assert!(matches!(m.items[0].position, Position::Global { alt_m, .. } if alt_m == 10.0));
    assert_eq!(
        m.items[1].command,
        Command::Waypoint {
            hold_s: 2.0,
            radius_m: None
        }
    );
    assert_eq!(m.items[2].command, Command::LoiterTime { time_s: 10.0 });
    assert_eq!(m.items[3].command, Command::Land);
    assert_eq!(m.items[3].origin, "mission.items[3]");
}

#[test]
fn every_shipped_mission_parses() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension()
            .is_some_and(|x| x == "waypoints" || x == "plan")
        {
            load(&p).unwrap_or_else(|e| panic!("{e}"));
            n += 1;
        }
    }
    assert!(n >= 4, "shipped missions: {n}");
}

#[test]
fn missing_file_names_it() {
    let e = load("/no/such/mission.waypoints").unwrap_err().to_string();
    assert!(e.contains("/no/such/mission.waypoints"), "{e}");
}
