//! Pass-through tables for a mission's legs (issue 11), shared by `ma-agent fly` and
//! `ma-agent eval --scenario missions`: the geometry of each intermediate waypoint
//! (next distance, turn) turned into a terminal cost and a table
//! (`cost_tables::passthrough`).

pub use crate::legs::turn_rad;
use crate::legs::Leg;
use anyhow::Result;
use automaton::{Library, Policy};
use cost_tables::passthrough::FamilyBin;
use std::collections::BTreeMap;
use std::sync::Arc;

/// The circle of a pass-through table, as a fraction of the waypoint's acceptance radius
/// (a margin for the flown path).
pub const PASS_CIRCLE_OF_RADIUS: f64 = 0.8;

/// Family members loaded beside each waypoint's own, in turn steps on either side: the
/// vehicle's approach (from where it is, not from the previous waypoint) may turn the
/// waypoint's corner by more or less than the mission's lines.
pub const APPROACH_TURN_BINS: i32 = 1;

/// Leg i's geometry at its waypoint: its length (from the previous waypoint, or home),
/// the next leg's length and the turn between them (clockwise).
struct Geometry {
    leg_m: f64,
    next_m: f64,
    turn: f64,
}

fn geometry(legs: &[Leg], i: usize) -> Geometry {
    let (leg, next) = (legs[i], legs[i + 1]);
    let (pn, pe) = if i == 0 {
        (0.0, 0.0)
    } else {
        (legs[i - 1].north_m, legs[i - 1].east_m)
    };
    Geometry {
        leg_m: (leg.north_m - pn).hypot(leg.east_m - pe),
        next_m: (next.north_m - leg.north_m).hypot(next.east_m - leg.east_m),
        turn: turn_rad((pn, pe), &leg, &next),
    }
}

/// Whether leg i is flown through: flagged, no hold, not the last.
fn passes(legs: &[Leg], i: usize) -> bool {
    i + 1 < legs.len() && legs[i].pass_through && legs[i].hold_s <= 0.0
}

/// The pass-through table of `grid` and `terminal`, solved with the hover table `base`'s
/// policy and settings (its values as the first bound, tightened by the tables of
/// `solved` that share the grid: `cost_tables::passthrough::build`).
fn solve_from_hover(
    lib: &Library,
    base: &Policy,
    grid: automaton::GridSpec,
    terminal: &automaton::table::Terminal,
    solved: &[&automaton::CostTable],
) -> Result<(automaton::CostTable, cost_tables::bellman::Stats)> {
    let h = &base.table.header;
    Ok(cost_tables::passthrough::build(
        lib,
        grid,
        h.policy,
        h.solver,
        terminal.clone(),
        Some(&base.table),
        solved,
    )?)
}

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
        let leg = legs[i];
        if !passes(legs, i) {
            continue;
        }
        let Geometry {
            leg_m,
            next_m,
            turn,
        } = geometry(legs, i);
        let next_policy = out[i + 1].as_ref().unwrap_or(base);
        let mut grid = passthrough::grid_for_leg(&h.grid, leg_m);
        grid.radius_m = PASS_CIRCLE_OF_RADIUS * leg.radius_m;
        let terminal = passthrough::terminal_from(next_policy, &grid, next_m, turn);
        let solve = || -> Result<automaton::CostTable> {
            let (t, s) = solve_from_hover(lib, base, grid, &terminal, &[])?;
            if cache {
                eprintln!("ma-agent: built in {:.1} s", s.wall_s);
            }
            Ok(t)
        };
        let t = if cache {
            cost_tables::cache::load_or_build_pass(lib, grid, h.policy, h.solver, Some(&terminal), || {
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
        out[i] = Some(Policy::new(t, lib, base.dt_s)?);
    }
    Ok(out)
}

/// Members of the precomputed pass-through family (`cost_tables::passthrough::FamilyBin`),
/// loaded from the table cache or built (and cached) on first use, shared by every mission
/// whose waypoints round to them. Keyed by bin and circle radius (mm). Cheap to clone (the
/// members are shared): a flight's family grows member by member as they are built.
#[derive(Clone, Default)]
pub struct Family {
    members: BTreeMap<FamilyKey, Arc<Policy>>,
}

/// A family member's key: its bin and circle radius, mm.
pub type FamilyKey = (FamilyBin, u32);

impl Family {
    /// The members that `missions` need, from the hover table `base`, each waypoint's own
    /// and the [`APPROACH_TURN_BINS`] turns on either side of it (for the approach the
    /// vehicle flies, see [`Family::choices_for`]); `on_build(k, n, bin)` before building
    /// the k-th missing one of n.
    pub fn for_missions<'l>(
        lib: &Library,
        base: &Policy,
        missions: impl IntoIterator<Item = &'l [Leg]>,
        on_build: &mut dyn FnMut(usize, usize, FamilyBin),
    ) -> Result<Family> {
        let mut keys: Vec<FamilyKey> = missions.into_iter().flat_map(Self::keys_for).collect();
        keys.sort();
        keys.dedup();
        Self::for_keys(lib, base, &keys, on_build)
    }

    /// The members `keys`, loaded or built in order (see [`Family::build_each`]).
    pub fn for_keys(
        lib: &Library,
        base: &Policy,
        keys: &[FamilyKey],
        on_build: &mut dyn FnMut(usize, usize, FamilyBin),
    ) -> Result<Family> {
        let mut family = Family::default();
        Self::build_each(lib, base, keys, &|_| None, on_build, &mut |key, p| {
            family.insert(key, p);
            true
        })?;
        Ok(family)
    }

    /// The keys of the members `legs` need, in the order the flight needs them: each
    /// waypoint's own member, first waypoint first, then the approach turns beside them.
    pub fn keys_for(legs: &[Leg]) -> Vec<FamilyKey> {
        Self::keys_for_where(legs, &|_| true)
    }

    /// Each pass-through waypoint's own member (its geometry's bin; without the approach
    /// turns beside it), first waypoint first, each once: what a flight needs to fly every
    /// waypoint through as planned.
    pub fn own_keys(legs: &[Leg]) -> Vec<FamilyKey> {
        Self::own_keys_where(legs, &|_| true)
    }

    /// [`Family::own_keys`] of the legs `which` takes (by index).
    fn own_keys_where(legs: &[Leg], which: &dyn Fn(usize) -> bool) -> Vec<FamilyKey> {
        let own = (0..legs.len())
            .filter(|&i| which(i))
            .filter_map(|i| Self::key(legs, i));
        first_of_each(own)
    }

    /// [`Family::keys_for`] of the legs `which` takes (by index).
    pub fn keys_for_where(legs: &[Leg], which: &dyn Fn(usize) -> bool) -> Vec<FamilyKey> {
        let own = Self::own_keys_where(legs, which);
        let beside = own.iter().flat_map(|&(bin, circle)| {
            (1..=APPROACH_TURN_BINS)
                .flat_map(move |k| [(bin.turned(-k), circle), (bin.turned(k), circle)])
        });
        first_of_each(own.iter().copied().chain(beside))
    }

    /// Loads or builds (into the cache) each member of `keys` in order, handing each to
    /// `got` as it comes (`got` returns false to stop); a member `have` holds when its turn
    /// comes (another thread's, loaded already) is handed as it is; `on_build(k, n, bin)`
    /// before building the k-th missing one of n.
    pub fn build_each(
        lib: &Library,
        base: &Policy,
        keys: &[FamilyKey],
        have: &dyn Fn(&FamilyKey) -> Option<Arc<Policy>>,
        on_build: &mut dyn FnMut(usize, usize, FamilyBin),
        got: &mut dyn FnMut(FamilyKey, Arc<Policy>) -> bool,
    ) -> Result<()> {
        let n = keys.len();
        let mut built = 0;
        // The members so far: the warm start of the next one to build.
        let mut so_far: Vec<Arc<Policy>> = Vec::new();
        for &key in keys {
            let member = match have(&key) {
                Some(m) => m,
                None => {
                    let solved: Vec<&automaton::CostTable> =
                        so_far.iter().map(|p| &p.table).collect();
                    Arc::new(Self::member(lib, base, key, &solved, &mut || {
                        built += 1;
                        on_build(built, n, key.0);
                    })?)
                }
            };
            so_far.push(member.clone());
            if !got(key, member) {
                break;
            }
        }
        Ok(())
    }

    /// The member `key` of the family of `base`, loaded from the cache or built into it
    /// (`on_build` first; warm-started from `solved`, members of the same family).
    fn member(
        lib: &Library,
        base: &Policy,
        key: FamilyKey,
        solved: &[&automaton::CostTable],
        on_build: &mut dyn FnMut(),
    ) -> Result<Policy> {
        let table = Self::member_table(lib, base, key, solved, on_build)?.0;
        Ok(Policy::new(table, lib, base.dt_s)?)
    }

    /// [`Family::member`]'s table, and whether it was built (false: from the cache).
    fn member_table(
        lib: &Library,
        base: &Policy,
        (bin, circle_mm): FamilyKey,
        solved: &[&automaton::CostTable],
        on_build: &mut dyn FnMut(),
    ) -> Result<(automaton::CostTable, bool)> {
        let h = &base.table.header;
        let grid = cost_tables::passthrough::family_grid(&h.grid, f64::from(circle_mm) / 1e3);
        let terminal =
            cost_tables::passthrough::terminal_from(base, &grid, bin.next_m(), bin.turn_rad());
        let (table, _, built) = cost_tables::cache::load_or_build_pass(
            lib,
            grid,
            h.policy,
            h.solver,
            Some(&terminal),
            || {
                on_build();
                Ok(solve_from_hover(lib, base, grid, &terminal, solved)?.0)
            },
        )?;
        Ok((table, built))
    }

    /// Every member of the family of `base` with a circle of `circle_mm`, into the table
    /// cache (`ma-agent cache fill`): those cached are checked and kept, the others built,
    /// each warm-started from all before it, in the order of [`Family::all_keys`] (every
    /// one has a neighbour before it). `on_member(k, n, bin, built)` after the k-th of n.
    /// Its own loop, not [`Family::build_each`]'s: it keeps the tables only, and makes no
    /// `Policy` (140-160 ms a member of `ardupilot-heli`) that nothing would use.
    pub fn fill(
        lib: &Library,
        base: &Policy,
        circle_mm: u32,
        on_member: &mut dyn FnMut(usize, usize, FamilyBin, bool),
    ) -> Result<()> {
        let keys = Self::all_keys(circle_mm);
        let mut so_far: Vec<automaton::CostTable> = Vec::with_capacity(keys.len());
        for (k, &key) in keys.iter().enumerate() {
            let solved: Vec<&automaton::CostTable> = so_far.iter().collect();
            let (table, built) = Self::member_table(lib, base, key, &solved, &mut || {})?;
            so_far.push(table);
            on_member(k + 1, keys.len(), key.0, built);
        }
        Ok(())
    }

    /// The whole family with a circle of `circle_mm`: for each next distance, nearest
    /// first, the turns from straight on outward (0, 30, -30, 60, ... 180 deg), so that a
    /// member's neighbours (the same turn at the distance before, the turn before) come
    /// before it.
    pub fn all_keys(circle_mm: u32) -> Vec<FamilyKey> {
        let mut keys: Vec<FamilyKey> = FamilyBin::all().map(|bin| (bin, circle_mm)).collect();
        keys.sort_by_key(|(b, _)| (b.next, b.turn.abs(), b.turn < 0));
        keys
    }

    /// A member more (shared, not copied).
    pub fn insert(&mut self, key: FamilyKey, policy: Arc<Policy>) {
        self.members.insert(key, policy);
    }

    /// How many members it holds.
    pub fn len(&self) -> usize {
        self.members.len()
    }

    pub fn is_empty(&self) -> bool {
        self.members.is_empty()
    }

    /// The members one mission needs, in the order it needs them ([`Family::keys_for`]),
    /// each handed to `got` as it is loaded or built (`fly`'s background builds), saying on
    /// stderr which member it builds; those `have` holds are handed as they are (see
    /// [`Family::build_each`]).
    pub fn build_for_mission(
        lib: &Library,
        base: &Policy,
        legs: &[Leg],
        have: &dyn Fn(&FamilyKey) -> Option<Arc<Policy>>,
        got: &mut dyn FnMut(FamilyKey, Arc<Policy>) -> bool,
    ) -> Result<()> {
        let mut on_build = |k: usize, n: usize, bin: FamilyBin| {
            eprintln!(
                "ma-agent: building pass-through family member {k} (next {:.0} m, turn {:.0} deg) of the {n} this mission uses (first use, cached)...",
                bin.next_m(),
                bin.turn_rad().to_degrees()
            )
        };
        Self::build_each(lib, base, &Self::keys_for(legs), have, &mut on_build, got)
    }

    /// The member `key`, if this family holds it.
    pub fn get(&self, key: &FamilyKey) -> Option<Arc<Policy>> {
        self.members.get(key).cloned()
    }

    fn key(legs: &[Leg], i: usize) -> Option<FamilyKey> {
        passes(legs, i).then(|| {
            let g = geometry(legs, i);
            let circle_mm = (PASS_CIRCLE_OF_RADIUS * legs[i].radius_m * 1e3).round() as u32;
            (FamilyBin::of(g.next_m, g.turn), circle_mm)
        })
    }

    /// Per leg, its member (None: a hover goal, or a member not loaded).
    pub fn for_legs(&self, legs: &[Leg]) -> Vec<Option<&Policy>> {
        (0..legs.len())
            .map(|i| {
                Self::key(legs, i)
                    .and_then(|k| self.members.get(&k))
                    .map(|p| &**p)
            })
            .collect()
    }

    /// Per leg, the members it may choose from by the vehicle's approach (the guidance's
    /// [`crate::guidance::Guidance::with_pass_choices`]): those of its next distance and
    /// circle, each with its turn, rad.
    pub fn choices_for(&self, legs: &[Leg]) -> Vec<Vec<(f64, &Policy)>> {
        (0..legs.len())
            .map(|i| {
                let Some((bin, circle)) = Self::key(legs, i) else {
                    return Vec::new();
                };
                self.members
                    .iter()
                    .filter(|((b, c), _)| b.next == bin.next && *c == circle)
                    .map(|((b, _), p)| (b.turn_rad(), &**p))
                    .collect()
            })
            .collect()
    }
}

/// `keys` in order, each at its first place only.
fn first_of_each(keys: impl Iterator<Item = FamilyKey>) -> Vec<FamilyKey> {
    let mut out: Vec<FamilyKey> = Vec::new();
    for key in keys {
        if !out.contains(&key) {
            out.push(key);
        }
    }
    out
}

/// A flight's pass-through tables: the precomputed family's members (chosen per leg, and
/// by the approach) or the mission's own ([`build`]; none when empty).
pub enum PassTables {
    Family(Family),
    Exact(Vec<Option<Policy>>),
}

impl PassTables {
    /// Per leg, its table (see [`Family::for_legs`]).
    pub fn tables(&self, legs: &[Leg]) -> Vec<Option<&Policy>> {
        match self {
            PassTables::Family(f) => f.for_legs(legs),
            PassTables::Exact(t) => t.iter().map(Option::as_ref).collect(),
        }
    }

    /// Per leg, the tables to choose from by the approach (see [`Family::choices_for`]);
    /// none for a mission's own.
    pub fn choices(&self, legs: &[Leg]) -> Vec<Vec<(f64, &Policy)>> {
        match self {
            PassTables::Family(f) => f.choices_for(legs),
            PassTables::Exact(_) => Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `cache fill`'s order: the whole family once, and every member after the first has a
    /// neighbour before it (the same turn one distance nearer, or the turn one step nearer
    /// straight on at its distance): its warm start.
    #[test]
    fn the_fill_order_builds_each_member_after_a_neighbour() {
        let keys = Family::all_keys(800);
        assert_eq!(keys.len(), 48);
        let mut sorted = keys.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), 48);
        assert!(keys.iter().all(|&(_, c)| c == 800));
        for (k, (bin, _)) in keys.iter().enumerate().skip(1) {
            let before = &keys[..k];
            let has = |b: FamilyBin| before.iter().any(|(x, _)| *x == b);
            let nearer_turn = bin.turned(-bin.turn.signum());
            let nearer_distance = FamilyBin {
                next: bin.next.wrapping_sub(1),
                ..*bin
            };
            assert!(
                has(nearer_turn) || has(nearer_distance),
                "{bin:?} has no neighbour before it"
            );
        }
    }
}
