//! A mission's legs as the guidance flies them: waypoints in metres from home (NED,
//! altitude up), and the turn at a waypoint, shared by the guidance core and the
//! pass-through tables.

/// One waypoint to reach in hover, in metres from home (NED), altitude up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Leg {
    pub north_m: f64,
    pub east_m: f64,
    pub alt_m: f64,
    pub radius_m: f64,
    pub hold_s: f64,
    /// Pass-through rule: an intermediate waypoint (not the last leg) flagged so is reached
    /// on entering its radius in any trim, and the flight goes on to the next leg without
    /// stopping (a running maneuver finishes first). ArduCopter likewise does not stop at a
    /// waypoint without a delay. The last leg, and legs with a hold time, end in hover.
    pub pass_through: bool,
}

/// Whether two missions' legs are the same to 1 cm in position and altitude (the same
/// mission placed from a home given twice, once as read from the file and once as the
/// vehicle reports it back in 1e-7 deg), radii, holds and pass-through rules exactly.
pub fn same_legs(a: &[Leg], b: &[Leg]) -> bool {
    let close = |x: f64, y: f64| (x - y).abs() < 0.01;
    a.len() == b.len()
        && a.iter().zip(b).all(|(a, b)| {
            close(a.north_m, b.north_m)
                && close(a.east_m, b.east_m)
                && close(a.alt_m, b.alt_m)
                && (a.radius_m, a.hold_s, a.pass_through) == (b.radius_m, b.hold_s, b.pass_through)
        })
}

/// The turn at waypoint `at` (rad, clockwise) of a path arriving from `from` (north, east)
/// and going on to `next`: the geometry a pass-through table is built for, from the
/// previous waypoint (`pass_tables::Family::for_missions`) or from the vehicle
/// (`guidance::Guidance::with_pass_choices`).
pub fn turn_rad(from: (f64, f64), at: &Leg, next: &Leg) -> f64 {
    let inbound = (at.east_m - from.1).atan2(at.north_m - from.0);
    let outbound = (next.east_m - at.east_m).atan2(next.north_m - at.north_m);
    automaton::frame::wrap_pi(outbound - inbound)
}
