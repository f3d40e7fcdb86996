//! Every library validation error names the file, the entry and the field.
use std::path::Path;

use automaton::Library;

const GOOD: &str = r#"
[meta]
name = "t"
complete = true

[[trim]]
id = 1
u_cmd = 0.0
v_cmd = 0.0
r_cmd = 0.0
u = 0.0
v = 0.0
r = 0.0
eps_u = 0.1
eps_v = 0.1
eps_r = 0.0

[[trim]]
id = 2
u_cmd = 2.0
v_cmd = 0.0
r_cmd = 0.0
u = 2.0
v = 0.0
r = 0.0
eps_u = 0.1
eps_v = 0.0
eps_r = 0.0

[[maneuver]]
id = 1
from = 1
to = 2
duration = 1.0
dx = 1.0
dy = 0.0
dpsi_deg = 0.0
eps_duration = 0.2
eps_dx = 0.1
eps_dy = 0.0
eps_dpsi_deg = 0.0

[[maneuver]]
id = 2
from = 2
to = 1
duration = 1.0
dx = 1.0
dy = 0.0
dpsi_deg = 0.0
eps_duration = 0.2
eps_dx = 0.1
eps_dy = 0.0
eps_dpsi_deg = 0.0
"#;

fn err(text: &str) -> String {
    Library::parse(text, Path::new("lib/bad.toml"))
        .expect_err("must be refused")
        .to_string()
}

fn check(text: &str, needles: &[&str]) {
    let e = err(text);
    assert!(e.starts_with("lib/bad.toml"), "no file name in: {e}");
    for n in needles {
        assert!(e.contains(n), "`{n}` missing in: {e}");
    }
}

#[test]
fn good_library_parses() {
    let lib = Library::parse(GOOD, Path::new("good.toml")).unwrap();
    assert_eq!(lib.trims.len(), 2);
    assert_eq!(lib.outgoing(lib.hover).len(), 1);
}

#[test]
fn duplicate_trim_id() {
    let t = GOOD.replacen("id = 2\nu_cmd = 2.0", "id = 1\nu_cmd = 2.0", 1);
    check(&t, &["trim 1", "duplicate trim id"]);
}

#[test]
fn duplicate_maneuver_id() {
    let t = GOOD.replacen("id = 2\nfrom = 2", "id = 1\nfrom = 2", 1);
    check(&t, &["maneuver 1", "duplicate maneuver id"]);
}

#[test]
fn maneuver_from_missing_trim() {
    check(
        &GOOD.replacen("from = 2", "from = 7", 1),
        &["maneuver 2", "`from`", "trim 7 does not exist"],
    );
    check(
        &GOOD.replacen("to = 2", "to = 9", 1),
        &["maneuver 1", "`to`", "trim 9 does not exist"],
    );
}

#[test]
fn non_finite_and_out_of_range_numbers() {
    check(
        &GOOD.replacen("eps_u = 0.1\neps_v = 0.0", "eps_u = nan\neps_v = 0.0", 1),
        &["trim 2", "`eps_u`", "not a finite number"],
    );
    check(
        &GOOD.replacen("u = 2.0\nv = 0.0", "u = 45.0\nv = 0.0", 1),
        &["trim 2", "`u`", "out of range"],
    );
    check(
        &GOOD.replacen("duration = 1.0", "duration = -1.0", 1),
        &["maneuver 1", "`duration`", "positive"],
    );
    check(
        &GOOD.replacen("eps_duration = 0.2", "eps_duration = 1.5", 1),
        &["maneuver 1", "`eps_duration`"],
    );
    check(
        &GOOD.replacen("dpsi_deg = 0.0", "dpsi_deg = inf", 1),
        &["maneuver 1", "`dpsi_deg`"],
    );
}

#[test]
fn complete_library_where_a_trim_cannot_reach_hover() {
    // Drop maneuver 2 (2 -> 1): trim 2 is a dead end.
    let cut = GOOD.rfind("[[maneuver]]").unwrap();
    check(
        &GOOD[..cut],
        &[
            "trim 2",
            "no sequence of maneuvers leads from this trim to hover",
        ],
    );
    // The same rows marked partial are accepted.
    let partial = GOOD[..cut].replace("complete = true", "complete = false");
    Library::parse(&partial, Path::new("p.toml")).unwrap();
}

#[test]
fn library_without_hover() {
    let t = GOOD.replacen("id = 1\nu_cmd = 0.0", "id = 1\nu_cmd = 0.5", 1);
    check(&t, &["no hover trim"]);
}

#[test]
fn unknown_field_and_syntax_errors_name_the_line() {
    let e = err(&GOOD.replacen("eps_r = 0.0", "eps_rr = 0.0", 1));
    assert!(e.contains("eps_rr") && e.contains("line"), "{e}");
    let e = err(&GOOD.replacen("u_cmd = 2.0", "u_cmd = = 2.0", 1));
    assert!(e.starts_with("lib/bad.toml") && e.contains("line"), "{e}");
    let e = err(&GOOD.replacen("dy = 0.0\n", "", 1));
    assert!(e.contains("missing field `dy`"), "{e}");
}

#[test]
fn missing_file_is_an_io_error_naming_it() {
    let e = Library::load("/nonexistent/lib.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("/nonexistent/lib.toml") && e.contains("cannot read"),
        "{e}"
    );
}

/// A third maneuver, 2 -> 2 with a course step of `step` deg.
fn with_course_step(text: &str, step: &str) -> String {
    format!(
        "{text}\n[[maneuver]]\nid = 3\nfrom = 2\nto = 2\nduration = 1.0\ndx = 1.0\ndy = 1.0\n\
         dpsi_deg = 90.0\neps_duration = 0.2\neps_dx = 0.1\neps_dy = 0.1\neps_dpsi_deg = 0.0\n\
         course_step_deg = {step}\n"
    )
}

#[test]
fn a_course_step_needs_the_course_frame_and_a_half_turn_at_most() {
    let course = GOOD.replacen(
        "complete = true",
        "complete = true\ncommand_frame = \"course\"",
        1,
    );
    let lib = Library::parse(&with_course_step(&course, "90.0"), Path::new("c.toml")).unwrap();
    assert_eq!(lib.maneuvers[2].course_step_deg, 90.0);
    // It keeps its step through the writer, and the step is part of the content.
    let again = Library::parse(&lib.to_toml(), Path::new("again.toml")).unwrap();
    assert_eq!(again.content_hash(), lib.content_hash());
    let other = Library::parse(&with_course_step(&course, "45.0"), Path::new("c.toml")).unwrap();
    assert_ne!(other.content_hash(), lib.content_hash());
    assert_eq!(lib.mirrored().maneuvers[2].course_step_deg, -90.0);
    check(
        &with_course_step(GOOD, "90.0"),
        &["maneuver 3", "`course_step_deg`", "command_frame"],
    );
    check(
        &with_course_step(&course, "200.0"),
        &["maneuver 3", "`course_step_deg`", "out of range"],
    );
    check(
        &with_course_step(&course, "0.0"),
        &["maneuver 3", "`to`", "from == to"],
    );
}

#[test]
fn acceleration_feed_forward_is_a_course_frame_library_s_and_survives_the_writer() {
    let ff = |frame: &str| {
        GOOD.replacen(
            "complete = true",
            &format!("complete = true\ncommand_frame = \"{frame}\"\naccel_feedforward = true"),
            1,
        )
    };
    let lib = Library::parse(&ff("course"), Path::new("ff.toml")).unwrap();
    assert!(lib.meta.accel_feedforward);
    let again = Library::parse(&lib.to_toml(), Path::new("again.toml")).unwrap();
    assert!(again.meta.accel_feedforward);
    // Without it (the default) the key is not written.
    let plain = Library::parse(GOOD, Path::new("t.toml")).unwrap();
    assert!(!plain.meta.accel_feedforward && !plain.to_toml().contains("accel_feedforward"));
    check(&ff("body"), &["meta", "accel_feedforward", "course"]);
}

#[test]
fn command_shaping_is_a_course_frame_library_s_checked_and_survives_the_writer() {
    let shaped = |frame: &str, accel: &str| {
        GOOD.replacen(
            "complete = true",
            &format!(
                "complete = true\ncommand_frame = \"{frame}\"\n\
                 command_shaping = {{ accel_m_s2 = {accel}, jerk_m_s3 = 4.5 }}"
            ),
            1,
        )
    };
    let lib = Library::parse(&shaped("course", "4.5"), Path::new("s.toml")).unwrap();
    let want = automaton::library::Shaping {
        accel_m_s2: 4.5,
        jerk_m_s3: 4.5,
    };
    assert_eq!(lib.meta.command_shaping, Some(want));
    let again = Library::parse(&lib.to_toml(), Path::new("again.toml")).unwrap();
    assert_eq!(again.meta.command_shaping, Some(want));
    let plain = Library::parse(GOOD, Path::new("t.toml")).unwrap();
    assert!(plain.meta.command_shaping.is_none() && !plain.to_toml().contains("command_shaping"));
    check(
        &shaped("body", "4.5"),
        &["meta", "command_shaping", "course"],
    );
    check(
        &shaped("course", "0.0"),
        &["meta.command_shaping", "`accel_m_s2`", "above 0"],
    );
    check(
        &shaped("course", "nan"),
        &["meta.command_shaping", "`accel_m_s2`"],
    );
}
