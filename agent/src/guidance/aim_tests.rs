//! Tests of where the core aims into a pass-through waypoint's circle ([`super::aim`]).

use super::course_step_tests::{course_lib, course_policy};
use super::*;

/// A pass-through leg to (north, east), radius 1 m (the last of a mission ends in hover).
pub(super) fn leg(north_m: f64, east_m: f64) -> Leg {
    Leg {
        north_m,
        east_m,
        alt_m: 10.0,
        radius_m: 1.0,
        hold_s: 0.0,
        pass_through: true,
    }
}

/// Flying north at 5 m/s, 10 m short of a waypoint 1.3 m to the east.
fn approaching() -> Estimate {
    Estimate {
        t_s: 0.0,
        north_m: 0.0,
        east_m: 0.0,
        alt_m: 10.0,
        heading_rad: 0.0,
        u_m_s: 5.0,
        v_m_s: 0.0,
        r_rad_s: 0.0,
    }
}

fn coasting(leg: usize, r_rad_s: f64) -> Output {
    Output {
        setpoint: Setpoint {
            u_m_s: 5.0,
            v_m_s: 0.0,
            alt_m: 10.0,
            r_rad_s,
        },
        activity: Activity::Coast { trim_id: 2 },
        leg,
        distance_m: 10.0,
        time_to_go_s: 2.0,
        reached: None,
        position_target: None,
        course_step_rad: 0.0,
    }
}

#[test]
fn only_a_straight_table_approach_to_a_pass_through_waypoint_is_pushed() {
    let lib = course_lib();
    let policy = course_policy(&lib);
    let legs = vec![leg(10.0, 1.3), leg(30.0, 1.3)];
    let pushed = |g: &mut Guidance, out: Output| {
        let mut out = out;
        g.aim_into_pass(&approaching(), &mut out);
        out.setpoint.v_m_s
    };
    let mut g = Guidance::new(&policy, &lib, legs.clone(), 0.05).with_aim(true);
    // The pass-through waypoint: turned right by the 0.4 m/s push (0.8 m to close in 2 s),
    // at the trim's 5 m/s: no speed limit is exceeded.
    let mut out = coasting(0, 0.0);
    g.aim_into_pass(&approaching(), &mut out);
    let (u, v) = (out.setpoint.u_m_s, out.setpoint.v_m_s);
    assert!((u.hypot(v) - 5.0).abs() < 1e-9, "{u} {v}");
    assert!((v.atan2(u) - 0.4f64.atan2(5.0)).abs() < 1e-9, "{u} {v}");
    // Not in a turn, not on the last leg (it ends in hover), not a baseline, not when off.
    assert_eq!(pushed(&mut g, coasting(0, 0.3)), 0.0, "turning");
    assert_eq!(pushed(&mut g, coasting(1, 0.0)), 0.0, "the last waypoint");
    let mut off = Guidance::new(&policy, &lib, legs.clone(), 0.05);
    assert_eq!(
        pushed(&mut off, coasting(0, 0.0)),
        0.0,
        "without --aim (the default)"
    );
    let mut baseline = Guidance::pursuit(&lib, legs.clone(), 0.05).with_aim(true);
    assert_eq!(pushed(&mut baseline, coasting(0, 0.0)), 0.0, "a baseline");
    // Under the capture fallback the autopilot has the waypoint.
    let captured = Output {
        activity: Activity::Capture,
        ..coasting(0, 0.0)
    };
    assert_eq!(pushed(&mut g, captured), 0.0, "captured");
}
