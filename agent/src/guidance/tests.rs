//! Tests of the guidance core.

use super::*;

pub(super) fn lib() -> Library {
    Library::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../cost-tables/library/xcell.toml"
    ))
    .unwrap()
}

fn policy(lib: &Library, spec: automaton::PolicySpec) -> Policy {
    let grid = cost_tables::defaults::default_grid(lib, 0.5);
    let settings = automaton::SolverSettings::default();
    let t = cost_tables::cache::load_or_solve(lib, grid, spec, settings, || {}).unwrap();
    Policy::new(t, lib, 0.05).unwrap()
}

pub(super) fn robust(lib: &Library) -> Policy {
    policy(lib, automaton::PolicySpec::robust())
}

fn nominal(lib: &Library) -> Policy {
    policy(lib, automaton::PolicySpec::nominal())
}

pub(super) fn at(t_s: f64, north_m: f64, east_m: f64) -> Estimate {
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

/// Waypoints whose radii already contain the vehicle are each reported reached, one
/// per step and in order, before the mission is done: none is lost (a 60 m acceptance
/// radius around a small mission used to end the flight after the first).
#[test]
fn waypoints_reached_at_once_are_each_reported() {
    let lib = lib();
    let policy = robust(&lib);
    for pass_through in [true, false] {
        let legs: Vec<Leg> = [(5.0, 0.0), (5.0, 5.0), (0.0, 0.0)]
            .iter()
            .map(|&(north_m, east_m)| Leg {
                north_m,
                east_m,
                alt_m: 10.0,
                radius_m: 60.0,
                hold_s: 0.0,
                pass_through,
            })
            .collect();
        let mut cores = vec![
            Guidance::new(&policy, &lib, legs.clone(), 0.05),
            Guidance::pursuit(&lib, legs.clone(), 0.05),
        ];
        if !pass_through {
            // wpnav's pass-through waypoints are done along its track, not on entering the
            // radius (ArduPilot's rule): see `wpnav_reports_each_waypoint_once_mid_turn`.
            cores.push(Guidance::wpnav(
                &lib,
                legs.clone(),
                0.05,
                WpnavParams::default(),
            ));
        }
        for mut g in cores {
            let mut reached = Vec::new();
            for k in 0..10 {
                let out = g.step(&at(0.05 * k as f64, 0.0, 0.0));
                reached.extend(out.reached.map(|r| r.index));
                if out.activity == Activity::Done {
                    break;
                }
            }
            assert_eq!(reached, vec![0, 1, 2], "pass-through {pass_through}");
        }
    }
}

/// Flies `g` on a vehicle that follows every set-point exactly (no dynamics); returns the
/// legs reached with their flight times and the vehicle's track, one point per step.
fn fly_kinematic(g: &mut Guidance, seconds: f64) -> (Vec<(usize, f64)>, Vec<[f64; 2]>) {
    let dt = 0.05;
    let (mut n, mut e, mut psi) = (0.0f64, 0.0f64, 0.0f64);
    let (mut u, mut v, mut r) = (0.0, 0.0, 0.0);
    let (mut reached, mut path) = (Vec::new(), Vec::new());
    for k in 0..(seconds / dt) as usize {
        let t_s = k as f64 * dt;
        let out = g.step(&Estimate {
            t_s,
            north_m: n,
            east_m: e,
            alt_m: 10.0,
            heading_rad: psi,
            u_m_s: u,
            v_m_s: v,
            r_rad_s: r,
        });
        reached.extend(out.reached.map(|x| (x.index, t_s)));
        if out.activity == Activity::Done {
            break;
        }
        (u, v, r) = (out.setpoint.u_m_s, out.setpoint.v_m_s, out.setpoint.r_rad_s);
        let (s, c) = psi.sin_cos();
        n += (u * c - v * s) * dt;
        e += (u * s + v * c) * dt;
        psi += r * dt;
        path.push([n, e]);
    }
    (reached, path)
}

/// wpnav (ArduPilot's S-curve legs) on a 30 m square with 1 m radii: every waypoint
/// reported once and in order, the corners cut inside WPNAV_RADIUS and done mid-turn, the
/// last reached in hover inside its radius, and sooner than stopping at each corner.
#[test]
fn wpnav_reports_each_waypoint_once_mid_turn() {
    let lib = lib();
    let square = [(30.0, 0.0), (30.0, 30.0), (0.0, 30.0), (0.0, 0.0)];
    let legs = |pass_through| -> Vec<Leg> {
        square
            .iter()
            .map(|&(north_m, east_m)| Leg {
                north_m,
                east_m,
                alt_m: 10.0,
                radius_m: 1.0,
                hold_s: 0.0,
                pass_through,
            })
            .collect()
    };
    let p = WpnavParams::default();
    let mut g = Guidance::wpnav(&lib, legs(true), 0.05, p);
    let (reached, path) = fly_kinematic(&mut g, 120.0);
    assert_eq!(
        reached.iter().map(|r| r.0).collect::<Vec<_>>(),
        vec![0, 1, 2, 3]
    );
    for (k, &(wn, we)) in square.iter().enumerate() {
        let closest = path
            .iter()
            .map(|q| (q[0] - wn).hypot(q[1] - we))
            .fold(f64::INFINITY, f64::min);
        if k < 3 {
            assert!(
                closest > 0.1 && closest < p.radius_m + 0.2,
                "corner {k}: {closest}"
            );
        } else {
            assert!(closest < 1.0, "last: {closest}");
        }
    }
    let mut stop = Guidance::wpnav(&lib, legs(false), 0.05, p);
    let (stopped, _) = fly_kinematic(&mut stop, 120.0);
    assert_eq!(stopped.len(), 4);
    let (through_s, stop_s) = (reached[3].1, stopped[3].1);
    assert!(
        through_s < stop_s - 5.0,
        "through {through_s} s, stopping {stop_s} s"
    );
}

/// Issue 13: during a maneuver the time-to-go counts down from the decision's value
/// (the maneuver's remaining time plus the table value after it), not the start
/// trim's value at the moving position.
#[test]
fn time_to_go_counts_down_through_a_maneuver() {
    let lib = lib();
    let policy = robust(&lib);
    let legs = vec![Leg {
        north_m: 20.0,
        east_m: 0.0,
        alt_m: 10.0,
        radius_m: 0.5,
        hold_s: 0.0,
        pass_through: false,
    }];
    let mut g = Guidance::new(&policy, &lib, legs, 0.05);
    let first = g.step(&at(0.0, 0.0, 0.0));
    let Activity::Maneuver { until_s, .. } = first.activity else {
        panic!("from hover 20 m short it starts a maneuver: {first:?}");
    };
    assert!(first.time_to_go_s.is_finite() && until_s > 0.2);
    let mid = g.step(&at(until_s / 2.0, 0.3, 0.0));
    assert!(matches!(mid.activity, Activity::Maneuver { .. }));
    assert!(
        (first.time_to_go_s - mid.time_to_go_s - until_s / 2.0).abs() < 1e-9,
        "{first:?} {mid:?}"
    );
    assert!(mid
        .activity
        .describe(&lib, until_s / 2.0)
        .starts_with("maneuver "));
}

#[test]
fn reaches_holds_then_goes_on_and_finishes() {
    let lib = lib();
    let legs = vec![
        Leg {
            north_m: 0.0,
            east_m: 0.0,
            alt_m: 10.0,
            radius_m: 0.5,
            hold_s: 2.0,
            pass_through: false,
        },
        Leg {
            north_m: 10.0,
            east_m: 0.0,
            alt_m: 12.0,
            radius_m: 0.5,
            hold_s: 0.0,
            pass_through: false,
        },
    ];
    let mut g = Guidance::pursuit(&lib, legs, 0.05);
    let out = g.step(&at(1.0, 0.1, 0.0));
    assert_eq!(out.reached.map(|r| r.index), Some(0));
    assert_eq!(out.activity, Activity::Holding { until_s: 3.0 });
    assert_eq!(
        g.step(&at(2.0, 0.1, 0.0)).activity,
        Activity::Holding { until_s: 3.0 }
    );
    // After the hold: the next leg, 10 m north, flown at the leg's altitude.
    let out = g.step(&at(3.0, 0.1, 0.0));
    assert_eq!(out.leg, 1);
    assert!(
        out.setpoint.u_m_s > 0.5 && out.setpoint.alt_m == 12.0,
        "{out:?}"
    );
    let out = g.step(&at(20.0, 10.0, 0.1));
    assert_eq!(
        out.reached.map(|r| (r.index, r.flown_time_s)),
        Some((1, 17.0))
    );
    assert_eq!(out.activity, Activity::Done);
}

#[test]
fn pass_through_waypoints_are_reached_at_speed_but_the_last_in_hover() {
    let lib = lib();
    let leg = |north_m, pass_through| Leg {
        north_m,
        east_m: 0.0,
        alt_m: 10.0,
        radius_m: 1.0,
        hold_s: 0.0,
        pass_through,
    };
    let fast = |t_s, north_m| Estimate {
        u_m_s: 2.0,
        ..at(t_s, north_m, 0.0)
    };
    for g in [
        &mut Guidance::pursuit(&lib, vec![leg(10.0, true), leg(20.0, true)], 0.05),
        &mut Guidance::new(
            &robust(&lib),
            &lib,
            vec![leg(10.0, true), leg(20.0, true)],
            0.05,
        ),
    ] {
        g.step(&fast(0.0, 0.0));
        // Inside the first radius at 2 m/s: passed, on to the second leg.
        let out = g.step(&fast(5.0, 9.5));
        assert_eq!(out.reached.map(|r| r.index), Some(0), "{out:?}");
        assert_eq!(out.leg, 1);
        // The last leg is not passed through at speed.
        let out = g.step(&fast(10.0, 19.6));
        assert_eq!(out.reached, None, "{out:?}");
    }
    // Without the flag the first waypoint is not reached at speed either.
    let mut g = Guidance::pursuit(&lib, vec![leg(10.0, false), leg(20.0, false)], 0.05);
    g.step(&fast(0.0, 0.0));
    assert_eq!(g.step(&fast(5.0, 9.5)).reached, None);
}

/// At 10 m/s two estimates 0.05 s apart are 0.5 m apart: a path through the edge of a 1 m
/// circle can have both outside. The straight path between them counts (not across a gap
/// of a dropped link).
#[test]
fn a_pass_through_waypoint_is_reached_when_the_path_between_two_estimates_crosses_it() {
    let lib = lib();
    let policy = robust(&lib);
    let leg = |north_m| Leg {
        north_m,
        east_m: 0.0,
        alt_m: 10.0,
        radius_m: 1.0,
        hold_s: 0.0,
        pass_through: true,
    };
    let fast = |t_s, north_m| Estimate {
        u_m_s: 10.0,
        ..at(t_s, north_m, 0.9)
    };
    for (gap_s, reached) in [(0.05, Some((0, 0.9))), (0.5, None)] {
        let mut g = Guidance::new(&policy, &lib, vec![leg(10.0), leg(40.0)], 0.05);
        // 1.08 m from the waypoint before and after it, 0.9 m abeam it.
        assert!(g.step(&fast(0.0, 9.4)).reached.is_none());
        let out = g.step(&fast(gap_s, 10.6));
        let got = out
            .reached
            .map(|r| (r.index, (r.error_m * 100.0).round() / 100.0));
        assert_eq!(got, reached, "gap {gap_s} s");
    }
}

/// North to (10, 0), then east: a right turn of 90 deg on the mission's lines, both
/// waypoints passed through.
fn right_turn_legs() -> Vec<Leg> {
    let leg = |north_m, east_m| Leg {
        north_m,
        east_m,
        alt_m: 10.0,
        radius_m: 1.0,
        hold_s: 0.0,
        pass_through: true,
    };
    vec![leg(10.0, 0.0), leg(10.0, 10.0)]
}

/// The first leg's pass-through choices: `straight` on, or `right` by 90 deg.
fn right_turn_choices<'a>(straight: &'a Policy, right: &'a Policy) -> Vec<Vec<(f64, &'a Policy)>> {
    vec![
        vec![(0.0, straight), (std::f64::consts::FRAC_PI_2, right)],
        Vec::new(),
    ]
}

/// With choices by turn, a pass-through leg decides with the table of the turn the
/// vehicle's approach makes at the waypoint, from where the vehicle is, and keeps it near.
#[test]
fn the_pass_through_table_is_chosen_by_the_approach_to_the_waypoint() {
    let lib = lib();
    let (straight, right) = (robust(&lib), robust(&lib));
    let legs = right_turn_legs();
    let choices = right_turn_choices(&straight, &right);
    let chosen = |g: &Guidance| {
        let p = g.pass_table().unwrap();
        (std::ptr::eq(p, &straight), std::ptr::eq(p, &right))
    };
    let mut g = Guidance::new(&straight, &lib, legs, 0.05).with_pass_choices(choices);
    g.step(&at(0.0, 0.0, 0.0));
    assert_eq!(
        chosen(&g),
        (false, true),
        "from home: the mission's right turn"
    );
    // Coming from the west, the waypoint's next leg goes straight on.
    g.step(&at(0.05, 10.0, -20.0));
    assert_eq!(chosen(&g), (true, false), "from the west: straight on");
    // Within APPROACH_FREEZE_M the choice stays, whatever the bearing.
    g.step(&at(0.1, 7.0, 0.0));
    assert_eq!(chosen(&g), (true, false), "kept near the waypoint");
}

/// A pass-through leg's predicted time is the plan of the table it started with: when that
/// table's open-loop plan from the leg's start enters the waypoint's circle, even when the
/// approach has changed the member since. (The table's value at the start less a member's
/// value at the flown entry made predictions of -2.6 s on ArduPilot's SITL, and its own
/// value there of -0.7 to 1.1 s for legs flown in 4.4-6.7 s.)
#[test]
fn a_pass_through_prediction_is_the_plan_of_the_table_it_started_with() {
    let lib = lib();
    let (right, straight) = (robust(&lib), nominal(&lib));
    let choices = right_turn_choices(&straight, &right);
    let legs = right_turn_legs();
    let mut g = Guidance::new(&straight, &lib, legs, 0.05).with_pass_choices(choices);
    let fast = |t_s, north_m, east_m| Estimate {
        u_m_s: 2.0,
        ..at(t_s, north_m, east_m)
    };
    // From home the right turn's member; from the west the straight one, kept near.
    g.step(&fast(0.0, 0.0, 0.0));
    let q = g.trim.unwrap();
    g.step(&fast(0.05, 10.0, -20.0));
    assert!(std::ptr::eq(g.pass_table().unwrap(), &straight));
    let out = g.step(&fast(0.1, 9.5, 0.0));
    let got = out.reached.expect("entered the radius").predicted_time_s;
    assert_eq!(g.trim, Some(q), "no maneuver ended in 0.1 s");
    let goal = automaton::plan::Goal {
        north_m: 10.0,
        east_m: 0.0,
        radius_m: right.table.header.grid.radius_m,
    };
    let start = automaton::frame::Pose::new(0.0, 0.0, 0.0);
    let want = automaton::plan::time_to_enter(&right, &lib, start, q, goal, 120.0)
        .expect("the plan enters the circle");
    assert!((got - want).abs() < 1e-9, "{got} against {want}");
    assert!(
        want >= (10.0 - goal.radius_m) / lib.max_speed_m_s(),
        "{want} s: faster than the top speed"
    );
    let with_new_member = right.time_to_go(10.0, 0.0, q) - straight.time_to_go(0.5, 0.0, q);
    assert!(
        (want - with_new_member).abs() > 0.01,
        "{want} {with_new_member}"
    );
}

#[test]
fn nearest_trim_is_the_measured_motion() {
    let lib = lib();
    let q = Guidance::nearest_trim(&lib, 2.9, 0.05, -1.15);
    assert_eq!(lib.trims[q].id, 20); // left turn at 3 m/s
    let q = Guidance::nearest_trim(&lib, 0.02, -0.01, 0.0);
    assert_eq!(q, lib.hover);
}

/// Issue 24: a vehicle that circles the last waypoint 1.3-1.8 m away (what the envelope
/// table flew on ArduPilot's SITL, whatever it commanded) is handed to the autopilot's
/// position controller within a few seconds, and the waypoint is then reached, counted as
/// captured, once the vehicle settles inside the radius. A pass-through waypoint circled
/// the same way is captured too, and reached on entering its radius.
#[test]
fn a_waypoint_circled_without_progress_is_captured_by_the_autopilot() {
    let lib = lib();
    let policy = robust(&lib);
    for pass_through in [false, true] {
        let legs = vec![
            Leg {
                north_m: 20.0,
                east_m: 0.0,
                alt_m: 10.0,
                radius_m: 1.0,
                hold_s: 0.0,
                pass_through,
            },
            Leg {
                north_m: 20.0,
                east_m: 30.0,
                alt_m: 10.0,
                radius_m: 1.0,
                hold_s: 0.0,
                pass_through: false,
            },
        ];
        let mut g = Guidance::new(&policy, &lib, legs, 0.05);
        let mut fell_back_at = None;
        for k in 0..400 {
            let t = k as f64 * 0.05;
            let a = 0.8 * t;
            let r = 1.55 + 0.25 * (2.0 * t).sin();
            let e = Estimate {
                u_m_s: 1.2,
                heading_rad: a + std::f64::consts::FRAC_PI_2,
                ..at(t, 20.0 + r * a.cos(), r * a.sin())
            };
            let o = g.step(&e);
            assert!(
                o.reached.is_none(),
                "circling outside the radius is not reaching"
            );
            if let Some(target) = o.position_target {
                assert_eq!((target.north_m, target.east_m), (20.0, 0.0));
                assert_eq!(o.activity, Activity::Capture);
                fell_back_at = Some(t);
                break;
            }
        }
        let t = fell_back_at.expect("the orbit was never handed to the autopilot");
        assert!(t <= 6.0, "fell back only after {t} s");
        // The autopilot brings the vehicle in: reached once inside and settled.
        let mut reached = None;
        for k in 1..100 {
            let t = t + k as f64 * 0.05;
            let d = (1.5 - 0.05 * k as f64).max(0.2);
            let o = g.step(&Estimate {
                u_m_s: if d > 0.2 { 0.5 } else { 0.1 },
                ..at(t, 20.0 + d, 0.0)
            });
            if let Some(r) = o.reached {
                reached = Some((r, d));
                break;
            }
        }
        let (r, d) = reached.expect("not reached under the capture");
        assert!(r.captured && r.index == 0 && r.error_m <= 1.0, "{r:?}");
        if pass_through {
            assert!(
                d > 0.9,
                "a pass-through waypoint is reached on entering the radius ({d} m)"
            );
        } else {
            assert!(d <= 0.25, "a stop waypoint is reached once settled ({d} m)");
        }
        assert_eq!(g.captures(), 1);
    }
}
