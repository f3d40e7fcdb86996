//! Unit tests of the readers (the golden files are in `tests/golden.rs`).
use super::*;

fn p(text: &str) -> Result<Mission, MissionError> {
    parse(text, Path::new("m.waypoints"))
}

#[test]
fn wpl_with_home_takeoff_waypoint_land() {
    let m = p(
        "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35.363262\t149.165237\t584.0\t1\n\
               1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t10\t1\n\
               2\t0\t3\t16\t2\t1.5\t0\t0\t-35.36\t149.166\t20\t1\n\
               3\t0\t3\t21\t0\t0\t0\t0\t0\t0\t0\t1\n",
    )
    .unwrap();
    assert_eq!(m.home.unwrap().alt_amsl_m, 584.0);
    assert_eq!(m.items.len(), 3);
    assert_eq!(m.items[0].command, Command::Takeoff);
    assert_eq!(
        m.items[1].command,
        Command::Waypoint {
            hold_s: 2.0,
            radius_m: Some(1.5)
        }
    );
    assert!(
        matches!(m.items[1].position, Position::Global { alt_m, amsl: false, .. } if alt_m == 20.0)
    );
    assert_eq!(m.items[2].command, Command::Land);
}

#[test]
fn errors_name_the_line_and_the_command() {
    let e = p(
        "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n1\t0\t3\t113\t0\t0\t0\t0\t0\t0\t0\t1\n",
    )
    .unwrap_err();
    let s = e.to_string();
    assert!(
        s.contains("m.waypoints") && s.contains("line 3") && s.contains("command 113"),
        "{s}"
    );
    let e =
        p("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n1\t0\t3\t16\t0\t0\t0\n").unwrap_err();
    assert!(
        e.to_string().contains("line 3") && e.to_string().contains("12"),
        "{e}"
    );
    let e = p(
        "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n1\t0\t3\t16\t0\t0\t0\t0\t95\t2\t3\t1\n",
    )
    .unwrap_err();
    assert!(e.to_string().contains("latitude 95"), "{e}");
    let e = p(
        "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n1\t0\t5\t16\t0\t0\t0\t0\t1\t2\t3\t1\n",
    )
    .unwrap_err();
    assert!(e.to_string().contains("frame 5"), "{e}");
    let e = p("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n").unwrap_err();
    assert!(e.to_string().contains("no items"), "{e}");
    let e = p("hello").unwrap_err();
    assert!(e.to_string().contains("not a mission file"), "{e}");
    let e = p("QGC WPL 110\n0\t1\t0\t16\tx\t0\t0\t0\t1\t2\t3\t1\n").unwrap_err();
    assert!(e.to_string().contains("parameter 1"), "{e}");
}

#[test]
fn plan_files() {
    let plan = r#"{"fileType":"Plan","version":1,"groundStation":"QGroundControl",
      "mission":{"version":2,"firmwareType":3,"vehicleType":4,"plannedHomePosition":[-35.3632,149.1652,584],
        "items":[{"type":"SimpleItem","command":22,"frame":3,"autoContinue":true,"doJumpId":1,"params":[0,0,0,null,0,0,10]},
                 {"type":"SimpleItem","command":16,"frame":3,"autoContinue":true,"doJumpId":2,"params":[0,0,0,null,-35.3631,149.1653,12]}]},
      "geoFence":{"version":2,"circles":[],"polygons":[]},"rallyPoints":{"version":2,"points":[]}}"#;
    let m = parse(plan, Path::new("m.plan")).unwrap();
    assert_eq!(m.items.len(), 2);
    assert!(m.home.is_some());
    let survey = plan.replace(
        r#"{"type":"SimpleItem","command":22"#,
        r#"{"type":"ComplexItem","complexItemType":"survey","command":22"#,
    );
    let e = parse(&survey, Path::new("m.plan")).unwrap_err();
    assert!(
        e.to_string().contains("mission.items[0]") && e.to_string().contains("survey"),
        "{e}"
    );
}

/// Every unsupported item is listed by line, not only the first; the lenient reader
/// flies the rest and keeps the list; a spline waypoint is a waypoint.
#[test]
fn unsupported_items_are_all_listed_and_can_be_skipped() {
    let text = "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35.363262\t149.165237\t584.0\t1\n\
                1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t10\t1\n\
                2\t0\t3\t82\t0\t0\t0\t0\t-35.3627\t149.1652\t10\t1\n\
                3\t0\t3\t113\t1\t5\t-1\t0\t0\t0\t0\t1\n\
                4\t0\t3\t16\t0\t0\t0\t0\t-35.3627\t149.1656\t10\t1\n\
                5\t0\t3\t92\t2\t-1\t0\t0\t0\t0\t0\t1\n";
    let e = p(text).unwrap_err().to_string();
    assert!(
        e.contains("line 5: command 113 is not supported (CONDITION_CHANGE_ALT)"),
        "{e}"
    );
    assert!(
        e.contains("line 7: command 92 is not supported (NAV_GUIDED_ENABLE)"),
        "{e}"
    );
    assert!(e.contains("--skip-unsupported"), "{e}");
    let m = parse_skipping(text, Path::new("m.waypoints")).unwrap();
    assert_eq!(m.items.len(), 3);
    assert_eq!(
        m.items[1].command,
        Command::Waypoint {
            hold_s: 0.0,
            radius_m: None
        }
    );
    let skipped: Vec<String> = m.skipped.iter().map(Unsupported::describe).collect();
    assert_eq!(
        skipped,
        [
            "line 5: command 113 (CONDITION_CHANGE_ALT)",
            "line 7: command 92 (NAV_GUIDED_ENABLE)"
        ]
    );
    // Mission Planner separates with spaces as well as tabs.
    let spaced = text.replace('\t', "  ");
    assert_eq!(
        parse_skipping(&spaced, Path::new("m.waypoints")).unwrap(),
        Mission {
            file: PathBuf::from("m.waypoints"),
            ..m
        }
    );
}

/// QGroundControl's two item forms, null as NaN, and a survey flown from the simple
/// items it stores (camera triggering among them; an unsupported item left out by the
/// lenient reader).
#[test]
fn plan_item_forms_and_survey_items() {
    let plan = r#"{"fileType":"Plan","version":1,"mission":{"version":2,"plannedHomePosition":[-35.3632,149.1652,584],
      "items":[
        {"type":"SimpleItem","command":22,"frame":3,"coordinate":[0,0,10],"params":[0,0,0,null]},
        {"type":"SimpleItem","command":16,"frame":3,"coordinate":[-35.3629,149.1652,12],"params":[0,1.5,0,null]},
        {"type":"ComplexItem","complexItemType":"survey","TransectStyleComplexItem":{"Items":[
          {"type":"SimpleItem","command":16,"frame":3,"params":[0,0,0,null,-35.3628,149.1653,12]},
          {"type":"SimpleItem","command":206,"frame":2,"params":[25,0,1,0,0,0,0]},
          {"type":"SimpleItem","command":16,"frame":3,"params":[0,0,0,null,-35.3628,149.1657,12]},
          {"type":"SimpleItem","command":113,"frame":2,"params":[0,0,0,0,0,0,0]}]}}]}}"#;
    let file = Path::new("m.plan");
    let e = parse(plan, file).unwrap_err().to_string();
    assert!(
        e.contains("mission.items[2].TransectStyleComplexItem.Items[3]: command 113 is not supported (CONDITION_CHANGE_ALT)"),
        "{e}"
    );
    let m = parse_skipping(plan, file).unwrap();
    assert_eq!(m.items.len(), 5);
    assert!(
        matches!(m.items[3].command, Command::Payload { command: 206, params } if params[0] == 25.0)
    );
    assert_eq!(
        m.items.iter().map(|i| i.seq).collect::<Vec<_>>(),
        [1, 2, 3, 4, 5]
    );
    assert_eq!(
        m.items[1].command,
        Command::Waypoint {
            hold_s: 0.0,
            radius_m: Some(1.5)
        }
    );
    assert!(matches!(m.items[4].position, Position::Global { lon_deg, .. } if lon_deg == 149.1657));
    assert_eq!(
        m.items[4].origin,
        "mission.items[2].TransectStyleComplexItem.Items[2]"
    );
    assert_eq!(m.skipped.len(), 1);
    let short = plan.replace(r#""coordinate":[-35.3629,149.1652,12],"#, "");
    let e = parse_skipping(&short, file).unwrap_err().to_string();
    assert!(
        e.contains("mission.items[1]") && e.contains("coordinate"),
        "{e}"
    );
}

/// A WPL mission with home at `home` and `rows` after it (INDEX FRAME COMMAND P1..P7).
fn wpl(rows: &[(u32, u32, [f64; 7])]) -> Mission {
    let mut t = String::from("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35.0\t149.0\t584.0\t1\n");
    for (k, (frame, command, p)) in rows.iter().enumerate() {
        let ps: Vec<String> = p.iter().map(|v| v.to_string()).collect();
        t += &format!("{}\t0\t{frame}\t{command}\t{}\t1\n", k + 1, ps.join("\t"));
    }
    p(&t).unwrap()
}

const WP: u32 = 16;
fn at(n: f64) -> [f64; 7] {
    [0.0, 0.0, 0.0, 0.0, -35.0 + n * 1e-4, 149.0, 10.0]
}

/// AP_Mission's order: DO commands between two navigation items run on the leg to the
/// second; a DO_JUMP repeats its count, then is passed over; after the last navigation
/// item only the first DO command runs.
#[test]
fn sequence_follows_jumps_and_places_do_commands() {
    let servo = [9.0, 1700.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let m = wpl(&[
        (3, 22, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 10.0]), // 1 take-off
        (3, WP, at(1.0)),                              // 2
        (2, 183, servo),                               // 3 servo, on the leg to 4
        (3, WP, at(2.0)),                              // 4
        (2, 177, [2.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0]), // 5 jump to 2, twice
        (3, WP, at(3.0)),                              // 6
        (2, 181, [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]), // 7 relay: started after the end
        (2, 183, servo),                               // 8 not started
    ]);
    assert_eq!(
        m.items.iter().map(|i| i.seq).collect::<Vec<_>>(),
        (1..=8).collect::<Vec<_>>()
    );
    let s = sequence(&m, 100).unwrap();
    let navs: Vec<(u32, u32)> = s
        .steps
        .iter()
        .map(|st| (m.items[st.nav].seq, st.lap))
        .collect();
    assert_eq!(
        navs,
        [
            (1, 1),
            (2, 1),
            (4, 1),
            (2, 2),
            (4, 2),
            (2, 3),
            (4, 3),
            (6, 3)
        ]
    );
    let servo_on: Vec<u32> = s
        .steps
        .iter()
        .filter(|st| !st.during.is_empty())
        .map(|st| m.items[st.nav].seq)
        .collect();
    assert_eq!(servo_on, [4, 4, 4]);
    assert_eq!(s.after.map(|k| m.items[k].seq), Some(7));
    assert_eq!(s.capped_at_lap, None);
}

/// A jump for ever stops at --max-laps and the mission goes on after it; a loop without
/// a navigation item and a jump to nowhere are refused, naming the line.
#[test]
fn jumps_for_ever_loops_and_bad_targets() {
    let m = wpl(&[
        (3, WP, at(1.0)),
        (3, WP, at(2.0)),
        (2, 177, [1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        (3, 20, [0.0; 7]),
    ]);
    let s = sequence(&m, 3).unwrap();
    assert_eq!(s.steps.len(), 7);
    assert_eq!(s.capped_at_lap, Some(3));
    assert_eq!(
        s.steps.last().map(|st| m.items[st.nav].command),
        Some(Command::ReturnToLaunch)
    );
    let looping = wpl(&[
        (3, WP, at(1.0)),
        (2, 183, [9.0, 1500.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        (2, 177, [2.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
    ]);
    let e = sequence(&looping, 10).unwrap_err().to_string();
    assert!(
        e.contains("line 5") && e.contains("without a navigation item"),
        "{e}"
    );
    let nowhere = wpl(&[
        (3, WP, at(1.0)),
        (2, 177, [9.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
    ]);
    let e = sequence(&nowhere, 10).unwrap_err().to_string();
    assert!(e.contains("line 4") && e.contains("item 9"), "{e}");
}

/// The commands of ArduCopter's AUTO, read from their parameters.
#[test]
fn mission_commands_are_read_from_their_parameters() {
    let m = wpl(&[
        (3, 18, [2.0, 0.0, -15.0, 0.0, -35.0001, 149.0, 10.0]),
        (3, 17, at(1.0)),
        (3, 31, at(2.0)),
        (2, 93, [4.0, -1.0, -1.0, -1.0, 0.0, 0.0, 0.0]),
        (2, 112, [3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        (2, 114, [5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        (2, 115, [90.0, 20.0, -1.0, 1.0, 0.0, 0.0, 0.0]),
        (2, 178, [1.0, 2.5, -1.0, 0.0, 0.0, 0.0, 0.0]),
        (3, 179, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        (2, 189, [0.0; 7]),
        (3, 201, [0.0, 0.0, 0.0, 0.0, -35.0, 149.0, 0.0]),
    ]);
    let c: Vec<Command> = m.items.iter().map(|i| i.command).collect();
    assert_eq!(
        c[0],
        Command::LoiterTurns {
            turns: 2.0,
            radius_m: 15.0,
            ccw: true
        }
    );
    assert_eq!(c[1], Command::LoiterUnlimited);
    assert_eq!(c[2], Command::LoiterToAlt);
    assert_eq!(c[3], Command::Delay { time_s: 4.0 });
    assert_eq!(c[4], Command::ConditionDelay { time_s: 3.0 });
    assert_eq!(c[5], Command::ConditionDistance { distance_m: 5.0 });
    assert_eq!(
        c[6],
        Command::ConditionYaw {
            angle_deg: 90.0,
            rate_deg_s: 20.0,
            direction: -1,
            relative: true
        }
    );
    assert_eq!(
        c[7],
        Command::ChangeSpeed {
            speed_m_s: Some(2.5)
        }
    );
    assert_eq!(c[8], Command::SetHome { current: true });
    assert_eq!(c[9], Command::LandStart);
    assert!(matches!(c[10], Command::Payload { command: 201, params } if params[4] == -35.0));
    assert!(c[..4].iter().all(Command::is_nav) && !c[4].is_nav() && c[5].is_condition());
    let e = p(
        "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n1\t0\t2\t93\t-1\t12\t0\t0\t0\t0\t0\t1\n",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("line 3") && e.contains("time of day"), "{e}");
}

/// A .plan's DO_JUMP names its target by doJumpId; the sequence uses mission numbers.
#[test]
fn plan_jumps_by_do_jump_id() {
    let plan = r#"{"fileType":"Plan","version":1,"mission":{"version":2,"plannedHomePosition":[-35.3632,149.1652,584],
      "items":[
        {"type":"SimpleItem","command":16,"frame":3,"doJumpId":7,"params":[0,0,0,null,-35.3629,149.1652,12]},
        {"type":"SimpleItem","command":16,"frame":3,"doJumpId":8,"params":[0,0,0,null,-35.3628,149.1652,12]},
        {"type":"SimpleItem","command":177,"frame":2,"doJumpId":9,"params":[7,1,0,0,0,0,0]}]}}"#;
    let m = parse(plan, Path::new("m.plan")).unwrap();
    assert_eq!(
        m.items[2].command,
        Command::Jump {
            target_seq: 1,
            repeat: 1
        }
    );
    assert_eq!(sequence(&m, 10).unwrap().steps.len(), 4);
    let bad = plan.replace("[7,1,", "[70,1,");
    let e = parse(&bad, Path::new("m.plan")).unwrap_err().to_string();
    assert!(
        e.contains("mission.items[2]") && e.contains("doJumpId 70"),
        "{e}"
    );
}
