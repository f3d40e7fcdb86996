//! Pass-through tables (issue 11): one table per intermediate waypoint, whose goal is to
//! enter the waypoint's circle in any trim, valued by what follows.
//!
//! The terminal cost of leg i comes from the table of leg i+1 (a pass-through table, or
//! the hover table for the last waypoint), evaluated from waypoint i: with the next
//! waypoint at distance L and turn theta from leg i's direction (clockwise), entering
//! circle i in trim q with waypoint i at relative bearing b leaves the next waypoint at
//! relative bearing theta + b, so `T(q, b) = J_{i+1}(L, theta + b, q)`. That takes the
//! vehicle to be on leg i's line when it enters (its heading is leg i's direction less b)
//! and at the waypoint's centre; off the line the next bearing is off by the angle between
//! the line and the vehicle's approach, and the next distance by up to the radius. Tables
//! are built backward from the last leg, so every terminal values the rest of the mission.

use crate::bellman::{solve_with_terminal, SolveError, Stats};
use automaton::table::Terminal;
use automaton::{CostTable, GridSpec, Library, Policy, PolicySpec, SolverSettings};

/// The terminal cost of a leg whose next waypoint is `next_distance_m` away at a turn of
/// `turn_rad`, from the next leg's policy.
pub fn terminal_from(
    next: &Policy,
    grid: &GridSpec,
    next_distance_m: f64,
    turn_rad: f64,
) -> Terminal {
    let nb = grid.n_bearing;
    let nq = grid.n_trims;
    let mut values_s = Vec::with_capacity(nq * nb);
    for q in 0..nq {
        for m in 0..nb {
            let b = automaton::frame::wrap_pi(turn_rad + grid.bearing(m));
            let v = next.time_to_go(next_distance_m, b, q);
            // Unreachable from there (an incomplete library): a large finite cost, so the
            // solver avoids entering that way.
            values_s.push(if v.is_finite() { v as f32 } else { 1.0e4 });
        }
    }
    Terminal {
        values_s,
        next_distance_m,
        turn_rad,
    }
}

/// The grid of a pass-through table for a leg of `leg_m`: the flight grid's steps and
/// radius, its range cut to the leg plus 10 m (at least 15 m), since the leg starts at
/// the previous waypoint.
pub fn grid_for_leg(flight: &GridSpec, leg_m: f64) -> GridSpec {
    let d_max = (leg_m + 10.0).max(15.0).min(flight.d_max_m());
    GridSpec::new(
        (d_max / 5.0).ceil() * 5.0,
        flight.dd_m,
        flight.n_bearing,
        flight.n_trims,
        flight.radius_m,
        flight.v_ext_m_s,
    )
}

/// Builds the pass-through table of one leg.
pub fn build(
    lib: &Library,
    grid: GridSpec,
    policy: PolicySpec,
    settings: SolverSettings,
    terminal: Terminal,
) -> Result<(CostTable, Stats), SolveError> {
    solve_with_terminal(lib, grid, policy, settings, Some(terminal), &mut |_, _| {})
}
