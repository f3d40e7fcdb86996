//! Tests of the end of a leg that ends in hover ([`super::reach`]).

use super::aim_tests::leg;
use super::reach::{nudge_speed_m_s, settled};
use super::tests::{at, lib, robust};
use super::*;
use std::f64::consts::FRAC_PI_2;

/// The last waypoint of a mission, `north_m`, `east_m` from home, radius 1 m.
fn last(north_m: f64, east_m: f64) -> Vec<Leg> {
    vec![leg(north_m, east_m)]
}

/// At home at `t_s`, flying forward at `u_m_s` on `heading_rad`.
fn moving(t_s: f64, u_m_s: f64, heading_rad: f64) -> Estimate {
    Estimate {
        heading_rad,
        u_m_s,
        ..at(t_s, 0.0, 0.0)
    }
}

/// Inside the radius with the table in hover, a vehicle still drifting at 0.35 m/s has not
/// reached the waypoint: it is commanded to hover until it is under 0.3 m/s (as AUTO is
/// timed), and reached then.
#[test]
fn the_last_waypoint_is_reached_once_the_vehicle_hovers_inside_its_radius() {
    let lib = lib();
    let policy = robust(&lib);
    let mut g = Guidance::new(&policy, &lib, last(0.5, 0.0), 0.05);
    for k in 0..5 {
        let out = g.step(&moving(0.05 * k as f64, 0.35, 0.0));
        assert_eq!(out.reached, None, "step {k}: {out:?}");
        assert_eq!(
            (out.setpoint.u_m_s, out.setpoint.v_m_s),
            (0.0, 0.0),
            "{out:?}"
        );
    }
    let out = g.step(&moving(0.25, 0.25, 0.0));
    assert_eq!(out.reached.map(|r| r.index), Some(0), "{out:?}");
    assert_eq!(out.activity, Activity::Done);
}

/// Turning in place inside the radius is not hovering either.
#[test]
fn turning_in_place_inside_the_radius_is_not_reached() {
    let est = Estimate {
        r_rad_s: 0.3,
        ..moving(0.0, 0.0, 0.0)
    };
    assert!(!settled(&est));
    assert!(settled(&Estimate {
        r_rad_s: 0.05,
        ..est
    }));
}

/// A maneuver to hover need not finish: the waypoint is reached as soon as the vehicle
/// hovers inside the radius, the maneuver's end trim (hover) held from then on.
#[test]
fn a_vehicle_hovering_inside_the_radius_under_a_maneuver_is_reached() {
    let lib = lib();
    let policy = robust(&lib);
    // 0.9 m out at 3 m/s: the table starts a maneuver (it cannot stop at once).
    let mut g = Guidance::new(&policy, &lib, last(0.9, 0.0), 0.05);
    let out = g.step(&moving(0.0, 3.0, 0.0));
    let Activity::Maneuver { until_s, .. } = out.activity else {
        panic!("expected a maneuver, got {out:?}");
    };
    assert!(until_s > 0.2, "{out:?}");
    let out = g.step(&moving(0.1, 0.2, 0.0));
    assert_eq!(out.reached.map(|r| r.index), Some(0), "{out:?}");
}

/// In hover 0.2 m outside the radius, the vehicle is nudged straight at the waypoint at
/// `nudge_speed_m_s(0.2)`, in the heading frame: sideways when the waypoint is abeam,
/// forward when it is ahead. Farther out (0.7 m), the table decides as before.
#[test]
fn just_outside_the_radius_in_hover_the_vehicle_is_nudged_straight_in() {
    let lib = lib();
    let policy = robust(&lib);
    let speed = nudge_speed_m_s(0.2);
    assert!((speed - 0.36).abs() < 1e-9, "{speed}");
    for (heading_rad, (u, v)) in [(0.0, (0.0, speed)), (FRAC_PI_2, (speed, 0.0))] {
        let mut g = Guidance::new(&policy, &lib, last(0.0, 1.2), 0.05);
        let out = g.step(&moving(0.0, 0.0, heading_rad));
        assert_eq!(out.activity, Activity::Nudge, "{out:?}");
        assert!((out.setpoint.u_m_s - u).abs() < 1e-9, "{out:?}");
        assert!((out.setpoint.v_m_s - v).abs() < 1e-9, "{out:?}");
    }
    let mut g = Guidance::new(&policy, &lib, last(0.0, 1.7), 0.05);
    let out = g.step(&moving(0.0, 0.0, 0.0));
    assert_ne!(out.activity, Activity::Nudge, "{out:?}");
}

/// A nudge begun 0.4 m out goes on while the lagging vehicle drifts out to 0.7 m first (on
/// ArduPilot's SITL it went on out by a few centimetres before turning in).
#[test]
fn a_nudge_goes_on_while_the_vehicle_drifts_out_a_little_first() {
    let lib = lib();
    let policy = robust(&lib);
    let mut g = Guidance::new(&policy, &lib, last(0.0, 1.4), 0.05);
    assert_eq!(g.step(&moving(0.0, 0.0, 0.0)).activity, Activity::Nudge);
    let drifted = Estimate {
        east_m: -0.3,
        v_m_s: -0.1,
        ..moving(0.05, 0.0, 0.0)
    };
    let out = g.step(&drifted);
    assert_eq!(out.activity, Activity::Nudge, "{out:?}");
    assert!(out.setpoint.v_m_s > 0.4, "{out:?}");
}

/// With the stop handed over (`--stop-handover`): where the table would start a maneuver
/// into hover 1.8 m out, the autopilot is given the position target at the waypoint
/// instead, from that step on, also once the vehicle has left the radius again; the
/// waypoint is reached once the vehicle hovers inside it. Without it, the table's maneuver
/// is flown as set-points.
#[test]
fn a_stop_handed_over_is_the_autopilots_position_target_until_the_vehicle_hovers_inside() {
    let lib = lib();
    let policy = robust(&lib);
    let fly = |handover: bool| {
        let mut g = Guidance::new(&policy, &lib, last(1.8, 0.0), 0.05).with_stop_handover(handover);
        let steps = [
            (0.0, 0.0, 3.0),
            (0.05, 0.1, 2.5),
            (0.5, 1.5, 1.5),
            (1.0, 3.0, 0.5),
        ]
        .map(|(t, north_m, u_m_s)| {
            g.step(&Estimate {
                north_m,
                ..moving(t, u_m_s, 0.0)
            })
        });
        (g, steps)
    };
    let (mut g, steps) = fly(true);
    for o in &steps {
        assert_eq!(o.activity, Activity::Stop, "{o:?}");
        let t = o.position_target.expect("a position target");
        assert_eq!((t.north_m, t.east_m, t.alt_m), (1.8, 0.0, 10.0), "{o:?}");
        assert!(o.reached.is_none(), "{o:?}");
    }
    let settled_inside = Estimate {
        north_m: 1.6,
        ..moving(1.5, 0.1, 0.0)
    };
    let out = g.step(&settled_inside);
    assert_eq!(
        out.reached.map(|r| (r.index, r.captured)),
        Some((0, false)),
        "{out:?}"
    );
    assert_eq!(g.captures(), 0);
    let (_, steps) = fly(false);
    let Activity::Maneuver { maneuver_id, .. } = steps[0].activity else {
        panic!("expected a maneuver, got {:?}", steps[0]);
    };
    let p = lib.maneuver_index(maneuver_id).unwrap();
    assert_eq!(lib.to_of(p), lib.hover, "a stop: {:?}", steps[0]);
    assert!(steps
        .iter()
        .all(|o| o.position_target.is_none() && o.activity != Activity::Stop));
}

/// A maneuver into hover already running near the waypoint is not handed over half-way
/// (ArduPilot would seed its velocity loop's integrator with the braking then, and back
/// away: `reach`'s doc): the stop is handed over once it has ended and the vehicle flies
/// the hover trim, not while it is still braking off it.
#[test]
fn a_running_maneuver_is_not_handed_over_until_it_ends() {
    let lib = lib();
    let policy = robust(&lib);
    let p = (0..lib.maneuvers.len())
        .find(|&p| lib.to_of(p) == lib.hover && lib.from_of(p) != lib.hover)
        .expect("a maneuver into hover");
    let running = || {
        let mut g = Guidance::new(&policy, &lib, last(2.5, 0.0), 0.05).with_stop_handover(true);
        g.trim = Some(lib.from_of(p));
        g.phase = Phase::Maneuver {
            p,
            until_s: 1.0,
            after_s: 0.0,
        };
        g
    };
    let mut g = running();
    let mid = g.step(&moving(0.5, 1.5, 0.0));
    assert!(
        matches!(mid.activity, Activity::Maneuver { .. }) && mid.position_target.is_none(),
        "{mid:?}"
    );
    let after = |u_m_s| {
        running().step(&Estimate {
            north_m: 0.5,
            ..moving(1.05, u_m_s, 0.0)
        })
    };
    let braking = after(0.6);
    assert!(braking.position_target.is_none(), "{braking:?}");
    let hovering = after(0.2);
    assert_eq!(hovering.activity, Activity::Stop, "{hovering:?}");
    assert!(hovering.position_target.is_some(), "{hovering:?}");
}
