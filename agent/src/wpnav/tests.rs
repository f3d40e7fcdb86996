use super::*;

#[test]
fn a_long_leg_ramps_to_wpnav_speed_within_the_accel_and_jerk_limits() {
    let p = WpnavParams::default();
    let c = SCurve::new(100.0, p.speed_m_s, p.accel_m_s2, p.jerk_m_s3);
    // 0 to 10 m/s at 2.5 m/s^2 and 1 m/s^3: 2.5 s of jerk, 1.5 s at 2.5 m/s^2, 2.5 s.
    assert!((c.accel_end_s() - 6.5).abs() < 1e-9, "{}", c.accel_end_s());
    let end = c.at(c.duration_s());
    assert_eq!(end, [100.0, 0.0, 0.0]);
    let (mut v_max, mut a_max, mut prev) = (0.0f64, 0.0f64, c.at(0.0));
    let dt = 0.01;
    for k in 1..=(c.duration_s() / dt) as usize {
        let x = c.at(k as f64 * dt);
        v_max = v_max.max(x[1]);
        a_max = a_max.max(x[2].abs());
        assert!(x[0] >= prev[0] - 1e-9, "never backward");
        assert!(
            (x[2] - prev[2]).abs() <= p.jerk_m_s3 * dt + 1e-9,
            "jerk limit"
        );
        prev = x;
    }
    assert!((v_max - 10.0).abs() < 1e-6 && (a_max - 2.5).abs() < 1e-6);
    // 32.5 m to reach 10 m/s, as much to stop, 35 m at 10 m/s.
    assert!(
        (c.duration_s() - (13.0 + 3.5)).abs() < 1e-6,
        "{}",
        c.duration_s()
    );
}

#[test]
fn a_short_leg_peaks_below_wpnav_speed_and_ends_on_the_waypoint() {
    let c = SCurve::new(24.0, 10.0, 2.5, 1.0);
    // Jerk-limited only: v_peak^1.5 = L sqrt(j) / 2, 5.24 m/s, 9.16 s.
    let peak = (0..1000)
        .map(|k| c.at(k as f64 * 0.01)[1])
        .fold(0.0, f64::max);
    assert!((peak - 12f64.powf(2.0 / 3.0)).abs() < 0.01, "{peak}");
    assert!((c.duration_s() - 4.0 * 12f64.powf(1.0 / 3.0)).abs() < 1e-3);
    assert!((c.at(c.duration_s() - 1e-9)[0] - 24.0).abs() < 1e-6);
    assert_eq!(SCurve::new(0.0, 10.0, 2.5, 1.0).duration_s(), 0.0);
}

/// Runs a track with the vehicle exactly on its target; returns the closest approach
/// to each waypoint and the time each leg was done.
fn run(track: &mut Track, waypoints: &[[f64; 2]]) -> (Vec<f64>, Vec<f64>) {
    let mut closest = vec![f64::INFINITY; waypoints.len()];
    let mut done = vec![f64::NAN; waypoints.len()];
    let mut target = track.target();
    let dt = 0.01;
    for step in 0..10_000 {
        target = track.advance(dt, target.pos, target.vel);
        let accel = target.accel[0].hypot(target.accel[1]);
        assert!(accel <= 2.0 * 2.5 + 1e-6, "corner acceleration {accel}");
        for (k, w) in waypoints.iter().enumerate() {
            closest[k] = closest[k].min((target.pos[0] - w[0]).hypot(target.pos[1] - w[1]));
            if done[k].is_nan() && track.leg_done(k) {
                done[k] = step as f64 * dt;
            }
        }
    }
    (closest, done)
}

#[test]
fn a_corner_is_cut_inside_wpnav_radius_and_the_waypoint_is_done_mid_turn() {
    let p = WpnavParams::default();
    let wps = [[30.0, 0.0], [30.0, 30.0]];
    let mut track = Track::new([0.0, 0.0], &[(wps[0], true), (wps[1], false)], p);
    let (closest, done) = run(&mut track, &wps);
    // The corner is cut (not flown through) but within WPNAV_RADIUS; the last is hit.
    assert!(closest[0] > 0.1 && closest[0] < p.radius_m, "{closest:?}");
    assert!(closest[1] < 1e-6);
    // Faster than stopping at the corner: two rest-to-rest legs.
    let stop_each = 2.0 * SCurve::new(30.0, 10.0, 2.5, 1.0).duration_s();
    assert!(done[1] < stop_each - 1.0, "{done:?} against {stop_each}");
    assert!(done[0] < done[1]);
}

#[test]
fn straight_on_through_a_waypoint_it_does_not_stop() {
    let p = WpnavParams::default();
    let wps = [[20.0, 0.0], [100.0, 0.0]];
    let mut track = Track::new([0.0, 0.0], &[(wps[0], true), (wps[1], false)], p);
    let mut target = track.target();
    let mut slowest_after_start = f64::INFINITY;
    for _ in 0..3000 {
        target = track.advance(0.01, target.pos, target.vel);
        if (5.0..95.0).contains(&target.pos[0]) {
            slowest_after_start = slowest_after_start.min(target.vel[0]);
        }
    }
    // It keeps more than half its speed through the collinear waypoint at 20 m.
    assert!(slowest_after_start > 3.0, "{slowest_after_start}");
}

#[test]
fn a_lagging_vehicle_slows_the_target() {
    let p = WpnavParams::default();
    let mut track = Track::new([0.0, 0.0], &[([100.0, 0.0], false)], p);
    for _ in 0..500 {
        track.advance(0.01, [0.0, 0.0], [0.0, 0.0]);
    }
    // A vehicle that does not move holds the target within a few metres of it.
    assert!(track.target().pos[0] < 3.0, "{:?}", track.target());
}

#[test]
fn follow_commands_the_target_velocity_and_turns_the_nose_along_it() {
    let p = WpnavParams::default();
    let t = Target {
        pos: [0.0, 0.0],
        vel: [0.0, 4.0],
        accel: [0.0, 0.0],
    };
    // Heading north, target moving east: 4 m/s to the right, turning right.
    let (u, v, r) = follow(&p, &t, [0.0, 0.0], 0.0);
    assert!(u.abs() < 1e-9 && (v - 4.0).abs() < 1e-9 && r == p.yaw_rate_rad_s);
    // 2 m behind the target: 2 m/s more, along the error.
    let (u, v, _) = follow(&p, &t, [0.0, -2.0], std::f64::consts::FRAC_PI_2);
    assert!((u - 6.0).abs() < 1e-9 && v.abs() < 1e-9);
}
