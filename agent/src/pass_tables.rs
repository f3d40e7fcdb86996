//! Pass-through tables for a mission's legs (issue 11), shared by `ma-agent fly` and
//! `ma-agent eval --scenario missions`: the geometry of each intermediate waypoint
//! (next distance, turn) turned into a terminal cost and a table
//! (`cost_tables::passthrough`).

use crate::guidance::Leg;
use anyhow::Result;
use automaton::{Library, Policy};

/// Pass-through tables for the intermediate waypoints without a hold, built backward from
/// the last (`cost_tables::passthrough`): each table's circle is 0.8 of the waypoint's
/// acceptance radius (margin for the flown path), its terminal cost the next leg's table
/// (the hover table `base` after the last pass-through waypoint). With `cache`, loaded
/// from and saved to the table cache (keyed by content), else solved in memory.
pub fn build(
    lib: &Library,
    base: &Policy,
    legs: &[Leg],
    cache: bool,
) -> Result<Vec<Option<Policy>>> {
    use cost_tables::passthrough;
    let mut out: Vec<Option<Policy>> = (0..legs.len()).map(|_| None).collect();
    let h = &base.table.header;
    for i in (0..legs.len().saturating_sub(1)).rev() {
        let (leg, next) = (legs[i], legs[i + 1]);
        if !leg.pass_through || leg.hold_s > 0.0 {
            continue;
        }
        let (pn, pe) = if i == 0 {
            (0.0, 0.0)
        } else {
            (legs[i - 1].north_m, legs[i - 1].east_m)
        };
        let inbound = (leg.east_m - pe).atan2(leg.north_m - pn);
        let outbound = (next.east_m - leg.east_m).atan2(next.north_m - leg.north_m);
        let turn = automaton::frame::wrap_pi(outbound - inbound);
        let next_m = (next.north_m - leg.north_m).hypot(next.east_m - leg.east_m);
        let leg_m = (leg.north_m - pn).hypot(leg.east_m - pe);
        let next_policy = out[i + 1].as_ref().unwrap_or(base);
        let mut grid = passthrough::grid_for_leg(&h.grid, leg_m);
        grid.radius_m = 0.8 * leg.radius_m;
        let terminal = passthrough::terminal_from(next_policy, &grid, next_m, turn);
        let solve = || -> Result<automaton::CostTable> {
            let (t, s) = passthrough::build(lib, grid, h.policy, h.solver, terminal.clone())?;
            if cache {
                eprintln!("ma-agent: built in {:.1} s", s.wall_s);
            }
            Ok(t)
        };
        let t = if cache {
            cost_tables::defaults::load_or_build_pass(lib, grid, h.policy, h.solver, Some(&terminal), || {
                eprintln!(
                    "ma-agent: building the pass-through table of waypoint {} (next {next_m:.1} m, turn {:.0} deg; first use)...",
                    i + 1,
                    turn.to_degrees()
                );
                solve()
            })?
            .0
        } else {
            solve()?
        };
        out[i] = Some(Policy::new(t, lib, 0.05)?);
    }
    Ok(out)
}
