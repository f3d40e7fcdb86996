//! Tests of the guidance core with a course-frame library (course steps).

use super::*;

fn at(t_s: f64, north_m: f64, east_m: f64) -> Estimate {
    Estimate {
        t_s,
        north_m,
        east_m,
        alt_m: 10.0,
        heading_rad: 0.0,
        u_m_s: 0.0,
        v_m_s: 0.0,
        r_rad_s: 0.0,
    }
}

/// A course-frame library of hover, forward at 2 m/s and the start towards the right
/// with a +90 deg course step.
pub(super) fn course_lib() -> Library {
    let row = |id: u32, from: u32, to: u32, dx: f64, dy: f64, dpsi: f64, step: f64| {
        format!(
            "[[maneuver]]\nid = {id}\nfrom = {from}\nto = {to}\nduration = 1.0\ndx = {dx}\n\
             dy = {dy}\ndpsi_deg = {dpsi}\neps_duration = 0.0\neps_dx = 0.0\neps_dy = 0.0\n\
             eps_dpsi_deg = 0.0\ncourse_step_deg = {step}\n"
        )
    };
    let trim = |id: u32, u: f64| {
        format!(
            "[[trim]]\nid = {id}\nu_cmd = {u}\nv_cmd = 0.0\nr_cmd = 0.0\nu = {u}\nv = 0.0\n\
             r = 0.0\neps_u = 0.0\neps_v = 0.0\neps_r = 0.0\n"
        )
    };
    let text = format!(
        "[meta]\nname = \"course-step-test\"\ncomplete = true\ncommand_frame = \"course\"\n\n{}{}{}{}{}",
        trim(1, 0.0),
        trim(2, 2.0),
        row(1, 1, 2, 1.0, 0.0, 0.0, 0.0),
        row(2, 2, 1, 1.0, 0.0, 0.0, 0.0),
        row(3, 1, 2, 0.0, 1.0, 90.0, 90.0),
    );
    Library::parse(&text, std::path::Path::new("course-step-test.toml")).unwrap()
}

/// The nominal table of [`course_lib`] over 20 m (cached).
pub(super) fn course_policy(lib: &Library) -> Policy {
    let grid =
        automaton::grid::GridSpec::new(20.0, 0.25, 72, lib.trims.len(), 0.5, lib.max_speed_m_s());
    let t = cost_tables::cache::load_or_solve(
        lib,
        grid,
        automaton::PolicySpec::nominal(),
        automaton::SolverSettings::default(),
        || {},
    )
    .unwrap();
    Policy::new(t, lib, 0.05).unwrap()
}

/// A maneuver with a course step says so on the step it starts, once: the command frame
/// steps the course then, and the rest of the maneuver flies about the new course.
#[test]
fn a_course_step_is_output_once_when_its_maneuver_starts() {
    let lib = course_lib();
    let policy = course_policy(&lib);
    let legs = vec![Leg {
        north_m: 0.0,
        east_m: 10.0,
        alt_m: 10.0,
        radius_m: 0.5,
        hold_s: 0.0,
        pass_through: false,
    }];
    let mut g = Guidance::new(&policy, &lib, legs, 0.05);
    // Hover heading north, the goal 10 m east: the stepped start is the way.
    let first = g.step(&at(0.0, 0.0, 0.0));
    assert_eq!(
        first.activity,
        Activity::Maneuver {
            maneuver_id: 3,
            until_s: 1.0
        },
        "{first:?}"
    );
    assert_eq!(first.course_step_rad, std::f64::consts::FRAC_PI_2);
    let mid = g.step(&Estimate {
        heading_rad: std::f64::consts::FRAC_PI_2,
        ..at(0.5, 0.0, 0.5)
    });
    assert!(matches!(mid.activity, Activity::Maneuver { .. }), "{mid:?}");
    assert_eq!(mid.course_step_rad, 0.0, "once");
}
