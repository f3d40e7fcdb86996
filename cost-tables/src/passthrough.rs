//! Pass-through tables (issue 11): one table per intermediate waypoint, whose goal is to
//! enter the waypoint's circle in any trim, valued by what follows.
//!
//! The terminal cost of leg i comes from the table of leg i+1 (a pass-through table, or
//! the hover table for the last waypoint), evaluated from the entry into circle i: with
//! the next waypoint at distance L and turn theta from leg i's direction (clockwise),
//! entering circle i (radius r) in trim q with waypoint i at relative bearing b, heading
//! along leg i, leaves the next waypoint at (L cos theta + r cos b, L sin theta + r sin b)
//! in the heading frame, so `T(q, b) = J_{i+1}(|that|, its bearing, q)`. A (q, b) table
//! does not know the heading at entry: this takes it to be the leg's direction, exact for
//! an entry anywhere on the circle while flying along the leg, pessimistic for an entry
//! already turned toward the next leg. Until stop 23 the entry was taken to be on the
//! leg's line, which reads the bearing b as a heading of -b: an entry grazing the inside
//! of the turn (b near -90 deg for a right turn) then counted as already turned by 90 deg
//! toward the next leg, and the policy aimed at such entries and flew the whole turn after
//! them (`missions/rectangle.waypoints`: 24.55-26.25 s, the last leg 3 s longer than
//! its table said; with this terminal 21.15-22.0 s). Tables
//! are built backward from the last leg, so every terminal values the rest of the mission.

use crate::bellman::{solve_from, SolveError, Stats};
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
    let r = grid.radius_m;
    let (sin_t, cos_t) = turn_rad.sin_cos();
    for q in 0..nq {
        for m in 0..nb {
            // Heading along the leg, waypoint i at bearing b and the circle's radius: the
            // next waypoint is L (cos theta, sin theta) + r (cos b, sin b) away in the
            // heading frame.
            let (sin_b, cos_b) = grid.bearing(m).sin_cos();
            let (x, y) = (
                next_distance_m * cos_t + r * cos_b,
                next_distance_m * sin_t + r * sin_b,
            );
            let v = next.time_to_go(x.hypot(y), y.atan2(x), q);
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

/// Builds the pass-through table of one leg; with `hover` (the hover table of the same
/// library and policy), from the warm start [`upper_bound_from_hover`], tightened by every
/// table of `solved` (pass-through tables of the same library, policy and grid, other
/// terminals) with [`upper_bound_from_member`]: the pointwise least of the bounds.
pub fn build(
    lib: &Library,
    grid: GridSpec,
    policy: PolicySpec,
    settings: SolverSettings,
    terminal: Terminal,
    hover: Option<&CostTable>,
    solved: &[&CostTable],
) -> Result<(CostTable, Stats), SolveError> {
    let mut upper = hover.and_then(|h| upper_bound_from_hover(h, &grid, &terminal));
    for other in solved {
        let Some(lift) = member_lift_s(other, &grid, &terminal) else {
            continue;
        };
        // In place: one full-grid vector however many members came before.
        match upper.as_mut() {
            Some(best) => best
                .iter_mut()
                .zip(&other.values)
                .for_each(|(b, v)| *b = b.min((v + lift).max(0.0))),
            None => upper = upper_bound_from_member(other, &grid, &terminal),
        }
    }
    solve_from(
        lib,
        grid,
        policy,
        settings,
        Some(terminal),
        upper.as_deref(),
        &mut |_, _| {},
    )
}

/// A warm start for a pass-through table from another one solved on the same grid with
/// the terminal cost `T_o`: `U(s, q) = J_o(s, q) + max (T - T_o)`, over every entry trim
/// and bearing. Flying the other table's policy enters the circle in some (q, b) and pays
/// T there instead of T_o, at most the largest difference more; the robust value alike
/// (the aggregations are monotone and a constant passes through them). `J_o` is a value
/// iteration's last iterate from above, so `U` is again a value that the Bellman operator
/// does not raise, and the iteration decreases from it to the same fixed point. Neighbours
/// of the family (the same turn at the next distance, the next turn) differ by a few
/// seconds where the hover bound [`upper_bound_from_hover`] is off by the largest
/// terminal. None unless `other` is a pass-through table of the same grid (every node,
/// the same circle) and trims.
pub fn upper_bound_from_member(
    other: &CostTable,
    grid: &GridSpec,
    terminal: &Terminal,
) -> Option<Vec<f32>> {
    let lift = member_lift_s(other, grid, terminal)?;
    Some(other.values.iter().map(|v| (v + lift).max(0.0)).collect())
}

/// [`upper_bound_from_member`]'s lift, `max (T - T_other)` and a margin, s; None unless
/// `other` shares the grid and trims.
fn member_lift_s(other: &CostTable, grid: &GridSpec, terminal: &Terminal) -> Option<f32> {
    let t_other = other.header.terminal.as_ref()?;
    if other.header.grid != *grid
        || t_other.values_s.len() != terminal.values_s.len()
        || other.values.len() != grid.len()
    {
        return None;
    }
    let lift = terminal
        .values_s
        .iter()
        .zip(&t_other.values_s)
        .map(|(t, o)| t - o)
        .fold(f32::NEG_INFINITY, f32::max);
    // Above the f32 roundings of the sums (the bound only has to hold, not to be tight).
    Some(lift + 1e-4 + lift.abs() * 1e-5)
}

/// A warm start for a pass-through table: the hover table's time plus the largest
/// terminal cost, `U(s, q) = J_hover(s, q) + max T`, an upper bound on the pass-through
/// time. Flying the hover table's policy from s ends in hover inside the hover table's
/// radius, inside the pass-through circle (at least as large), so it enters the circle
/// no later, in some trim, and pays at most max T there; the perturbed branches of the
/// robust value alike (the aggregations are monotone and a constant passes through them).
/// None when the hover table's grid does not share the nodes of `grid` (same steps,
/// bearings and trims, at least as many distance rows: a cut grid takes the first rows)
/// or its radius is larger.
pub fn upper_bound_from_hover(
    hover: &CostTable,
    grid: &GridSpec,
    terminal: &Terminal,
) -> Option<Vec<f32>> {
    let h = &hover.header.grid;
    let same_nodes = h.dd_m == grid.dd_m
        && h.n_bearing == grid.n_bearing
        && h.n_trims == grid.n_trims
        && h.n_d >= grid.n_d
        && h.radius_m <= grid.radius_m
        && hover.header.terminal.is_none();
    if !same_nodes {
        return None;
    }
    let t_max = terminal.values_s.iter().copied().fold(0.0f32, f32::max);
    let rows = grid.n_d * grid.n_bearing;
    let mut upper = Vec::with_capacity(grid.len());
    for q in 0..grid.n_trims {
        let slab = &hover.values[q * h.slab()..q * h.slab() + rows];
        upper.extend(slab.iter().map(|v| v + t_max));
    }
    Some(upper)
}

/// Next-waypoint distances of the precomputed family, m (nearest on a log scale; farther
/// than the last counts as the last: beyond it the hover table's value grows by the
/// extension's coasting time, nearly the same for every entry state, so decisions hardly
/// change).
pub const FAMILY_NEXT_M: [f64; 4] = [5.0, 10.0, 20.0, 40.0];
/// Turn step of the precomputed family, deg: 12 turns, -150 to 180.
pub const FAMILY_TURN_STEP_DEG: f64 = 30.0;
const FAMILY_TURNS: i32 = 12;

/// One member of the precomputed pass-through family (issue 11: one set of tables serves
/// any mission): a waypoint's geometry, next distance and turn, to the nearest bin. Its
/// table has the full flight grid, so it serves a leg of any length, and its terminal
/// cost comes from the hover table: `T(q, b) = J_hover(L, theta + b, q)` for the bin's L
/// and theta (see the module doc). Against a mission's own tables (`terminal_from` the
/// next leg's pass-through table, the exact turn and distance) it differs by the turn's
/// rounding (at most 15 deg), the distance's, and by valuing the rest of the mission as a
/// hover at the next waypoint.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FamilyBin {
    /// Index into [`FAMILY_NEXT_M`].
    pub next: usize,
    /// Turn in steps of [`FAMILY_TURN_STEP_DEG`], -5..=6 (clockwise positive).
    pub turn: i32,
}

impl FamilyBin {
    /// The member for a waypoint whose next waypoint is `next_m` away at a turn of
    /// `turn_rad` (clockwise from this leg's direction).
    pub fn of(next_m: f64, turn_rad: f64) -> FamilyBin {
        let l = next_m.max(1e-3).ln();
        let next = (0..FAMILY_NEXT_M.len())
            .min_by(|&a, &b| {
                let da = (l - FAMILY_NEXT_M[a].ln()).abs();
                let db = (l - FAMILY_NEXT_M[b].ln()).abs();
                da.total_cmp(&db)
            })
            .unwrap_or(0);
        let step = FAMILY_TURN_STEP_DEG.to_radians();
        let mut turn = (automaton::frame::wrap_pi(turn_rad) / step).round() as i32;
        if turn <= -FAMILY_TURNS / 2 {
            turn += FAMILY_TURNS;
        }
        FamilyBin { next, turn }
    }

    /// The member `k` turn steps clockwise of this one (wrapping around).
    pub fn turned(self, k: i32) -> FamilyBin {
        let t =
            (self.turn + k + FAMILY_TURNS / 2 - 1).rem_euclid(FAMILY_TURNS) - FAMILY_TURNS / 2 + 1;
        FamilyBin { turn: t, ..self }
    }

    pub fn next_m(self) -> f64 {
        FAMILY_NEXT_M[self.next]
    }

    pub fn turn_rad(self) -> f64 {
        f64::from(self.turn) * FAMILY_TURN_STEP_DEG.to_radians()
    }

    /// Every member: 4 distances x 12 turns.
    pub fn all() -> impl Iterator<Item = FamilyBin> {
        (0..FAMILY_NEXT_M.len()).flat_map(|next| {
            (-FAMILY_TURNS / 2 + 1..=FAMILY_TURNS / 2).map(move |turn| FamilyBin { next, turn })
        })
    }
}

/// A family member's grid: the flight grid with the circle of radius `circle_m`.
pub fn family_grid(flight: &GridSpec, circle_m: f64) -> GridSpec {
    GridSpec {
        radius_m: circle_m,
        ..*flight
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn family_bins_round_to_the_nearest_member() {
        let b = FamilyBin::of(13.0, 100f64.to_radians());
        assert_eq!((b.next_m(), b.turn), (10.0, 3));
        // 14.2 m is nearer 20 m than 10 m on a log scale (sqrt(200) = 14.14).
        assert_eq!(FamilyBin::of(14.2, 0.0).next_m(), 20.0);
        assert_eq!(FamilyBin::of(300.0, 0.0).next_m(), 40.0);
        assert_eq!(FamilyBin::of(1.0, 0.0).next_m(), 5.0);
        // A reversal either way is the same member; -160 deg rounds to 180 deg too.
        assert_eq!(FamilyBin::of(20.0, std::f64::consts::PI).turn, 6);
        assert_eq!(FamilyBin::of(20.0, -170f64.to_radians()).turn, 6);
        assert_eq!(FamilyBin::of(20.0, -150f64.to_radians()).turn, -5);
        let all: Vec<FamilyBin> = FamilyBin::all().collect();
        assert_eq!(all.len(), 48);
        for b in &all {
            assert_eq!(FamilyBin::of(b.next_m(), b.turn_rad()), *b);
            // A neighbour is the member of the turn one step on, around the full circle.
            for k in [-7, -1, 1, 12] {
                let t = b.turn_rad() + f64::from(k) * FAMILY_TURN_STEP_DEG.to_radians();
                assert_eq!(b.turned(k), FamilyBin::of(b.next_m(), t), "{b:?} {k}");
            }
        }
    }
}
