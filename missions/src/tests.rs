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
        "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n1\t0\t3\t183\t0\t0\t0\t0\t0\t0\t0\t1\n",
    )
    .unwrap_err();
    let s = e.to_string();
    assert!(
        s.contains("m.waypoints") && s.contains("line 3") && s.contains("command 183"),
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
                3\t0\t3\t178\t1\t5\t-1\t0\t0\t0\t0\t1\n\
                4\t0\t3\t16\t0\t0\t0\t0\t-35.3627\t149.1656\t10\t1\n\
                5\t0\t3\t177\t2\t-1\t0\t0\t0\t0\t0\t1\n";
    let e = p(text).unwrap_err().to_string();
    assert!(
        e.contains("line 5: command 178 is not supported (DO_CHANGE_SPEED)"),
        "{e}"
    );
    assert!(
        e.contains("line 7: command 177 is not supported (DO_JUMP)"),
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
            "line 5: command 178 (DO_CHANGE_SPEED)",
            "line 7: command 177 (DO_JUMP)"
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
/// items it stores (camera triggering among them, left out by the lenient reader).
#[test]
fn plan_item_forms_and_survey_items() {
    let plan = r#"{"fileType":"Plan","version":1,"mission":{"version":2,"plannedHomePosition":[-35.3632,149.1652,584],
      "items":[
        {"type":"SimpleItem","command":22,"frame":3,"coordinate":[0,0,10],"params":[0,0,0,null]},
        {"type":"SimpleItem","command":16,"frame":3,"coordinate":[-35.3629,149.1652,12],"params":[0,1.5,0,null]},
        {"type":"ComplexItem","complexItemType":"survey","TransectStyleComplexItem":{"Items":[
          {"type":"SimpleItem","command":16,"frame":3,"params":[0,0,0,null,-35.3628,149.1653,12]},
          {"type":"SimpleItem","command":206,"frame":2,"params":[25,0,1,0,0,0,0]},
          {"type":"SimpleItem","command":16,"frame":3,"params":[0,0,0,null,-35.3628,149.1657,12]}]}}]}}"#;
    let file = Path::new("m.plan");
    let e = parse(plan, file).unwrap_err().to_string();
    assert!(
        e.contains("mission.items[2].TransectStyleComplexItem.Items[1]: command 206 is not supported (DO_SET_CAM_TRIGG_DIST)"),
        "{e}"
    );
    let m = parse_skipping(plan, file).unwrap();
    assert_eq!(m.items.len(), 4);
    assert_eq!(
        m.items[1].command,
        Command::Waypoint {
            hold_s: 0.0,
            radius_m: Some(1.5)
        }
    );
    assert!(matches!(m.items[3].position, Position::Global { lon_deg, .. } if lon_deg == 149.1657));
    assert_eq!(
        m.items[3].origin,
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
