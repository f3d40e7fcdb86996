//! Passing through a waypoint: the pass-through tables per leg (or chosen by the
//! vehicle's approach among the family's), and the look-ahead that decides for the next
//! waypoint while the active one is flown through.

use super::Guidance;
use crate::legs::turn_rad;
use automaton::frame::Pose;
use automaton::Policy;

/// Distance to a pass-through waypoint inside which its table chosen by the approach is
/// kept, m (nearer, the bearing from the vehicle swings with every metre it is off the
/// line). Not sensitive: over 400 seeds of the missions scenario robust-family minus wpnav
/// is -0.52 s at 2 m, -0.50 s at 4 m, -0.45 s at 8 m (stop 25).
pub const APPROACH_FREEZE_M: f64 = 4.0;

/// Flying through a pass-through waypoint on the way to the next: the policy decides for
/// the next waypoint as soon as its open-loop plan from the current state passes within
/// this fraction of the active waypoint's radius (the rest is margin for the flown path's
/// deviation from the plan), and keeps doing so while the plan passes within
/// [`PASS_KEEP`] of it. Otherwise it decides for the active waypoint, in hover, as before.
pub const PASS_SWITCH: f64 = 0.5;
/// See [`PASS_SWITCH`].
pub const PASS_KEEP: f64 = 0.9;
/// Planned time the pass-through test looks ahead, s.
pub const PASS_HORIZON_S: f64 = 60.0;

impl<'a> Guidance<'a> {
    /// Pass-through tables, one per leg (None: the leg uses the hover table): a leg with
    /// one decides with it (goal: enter the circle, valued by the rest of the mission,
    /// `cost_tables::passthrough`) instead of looking ahead with the hover table.
    pub fn with_pass_tables(mut self, tables: Vec<Option<&'a Policy>>) -> Self {
        self.pass_tables = tables;
        self
    }

    /// Pass-through tables to choose from, per leg, each with the turn at its waypoint it
    /// was built for (rad, clockwise; `agent::pass_tables::Family::choices_for`). The
    /// tables value the rest of the mission as if the vehicle entered the circle heading
    /// along its line of approach. With choices, that line is taken from where the vehicle
    /// is, not from the previous waypoint: after a corner flown wide, or a start facing
    /// away, the turn it will have to fly at this waypoint is not the mission's. The table
    /// of the nearest turn is taken at every step until [`APPROACH_FREEZE_M`] from the
    /// waypoint, then kept.
    pub fn with_pass_choices(mut self, choices: Vec<Vec<(f64, &'a Policy)>>) -> Self {
        self.pass_choices = choices;
        self
    }

    /// Pass-through tables that arrive during the flight ([`Guidance::with_pass_tables`]
    /// and [`Guidance::with_pass_choices`]): the next decision uses them.
    pub fn set_pass_tables(
        &mut self,
        tables: Vec<Option<&'a Policy>>,
        choices: Vec<Vec<(f64, &'a Policy)>>,
    ) {
        self.pass_tables = tables;
        self.pass_choices = choices;
    }

    /// The pass-through table for the approach from (north, east), see
    /// [`Guidance::with_pass_choices`].
    pub(super) fn choose_pass_table(&mut self, north_m: f64, east_m: f64) {
        let (k, legs) = (self.leg, &self.legs);
        let Some(choices) = self.pass_choices.get(k).filter(|c| !c.is_empty()) else {
            return;
        };
        let (Some(leg), Some(next)) = (legs.get(k), legs.get(k + 1)) else {
            return;
        };
        if (leg.north_m - north_m).hypot(leg.east_m - east_m) <= APPROACH_FREEZE_M {
            return;
        }
        let best = closest_turn(choices, turn_rad((north_m, east_m), leg, next));
        if self.pass_tables.len() < legs.len() {
            self.pass_tables.resize(legs.len(), None);
        }
        self.pass_tables[k] = best;
    }

    /// The table leg `k` is flown with from an approach at (north, east): its
    /// pass-through table for that approach's turn (as [`Guidance::choose_pass_table`]
    /// picks it), the one built for it, else the hover table; whether it is passed
    /// through. None without tables or beyond the legs.
    pub fn leg_table(&self, k: usize, north_m: f64, east_m: f64) -> Option<(&'a Policy, bool)> {
        let hover = self.policy?;
        let leg = self.legs.get(k)?;
        if !self.leg_passes(k) {
            return Some((hover, false));
        }
        let next = self.legs.get(k + 1)?;
        let turn = turn_rad((north_m, east_m), leg, next);
        let chosen = self.pass_choices.get(k).and_then(|c| closest_turn(c, turn));
        let table = chosen.or_else(|| self.pass_tables.get(k).copied().flatten());
        Some(table.map_or((hover, false), |t| (t, true)))
    }

    pub(super) fn pass_table(&self) -> Option<&'a Policy> {
        self.pass_tables.get(self.leg).copied().flatten()
    }

    /// Whether to decide for the next waypoint now: the active one is passed through and
    /// the policy's plan for the next, from here, flies through its radius (see
    /// [`PASS_SWITCH`]).
    pub(super) fn aim_through(&self, policy: &Policy, pose: Pose, q: usize) -> bool {
        if !self.passes() {
            return false;
        }
        let (leg, next) = (self.legs[self.leg], self.legs[self.leg + 1]);
        let goal = automaton::plan::Goal {
            north_m: next.north_m,
            east_m: next.east_m,
            radius_m: next.radius_m,
        };
        let share = if self.aiming_next {
            PASS_KEEP
        } else {
            PASS_SWITCH
        };
        automaton::plan::passes_via(
            policy,
            self.lib,
            pose,
            q,
            goal,
            automaton::plan::Goal {
                north_m: leg.north_m,
                east_m: leg.east_m,
                radius_m: share * leg.radius_m,
            },
            PASS_HORIZON_S,
        )
    }

    /// Whether the active leg is passed through (see [`Leg::pass_through`]).
    pub(super) fn passes(&self) -> bool {
        self.leg_passes(self.leg)
    }

    /// Whether leg `k` is passed through: flagged so, no hold, not the last.
    pub(super) fn leg_passes(&self, k: usize) -> bool {
        let leg = &self.legs[k];
        leg.pass_through
            && leg.hold_s <= 0.0
            && self.hold_headings.get(k).is_none_or(Option::is_none)
            && k + 1 < self.legs.len()
    }
}

/// The table of `choices` (by turn, rad) whose turn is nearest `turn`.
fn closest_turn<'a>(choices: &[(f64, &'a Policy)], turn: f64) -> Option<&'a Policy> {
    let off = |t: f64| automaton::frame::wrap_pi(t - turn).abs();
    choices
        .iter()
        .min_by(|a, b| off(a.0).total_cmp(&off(b.0)))
        .map(|&(_, p)| p)
}
