//! A leg's prediction (`LegResult::predicted_time_s`): the table's time for the leg, made
//! at its first decision, to set against the time flown.

use super::*;

/// The active leg's start, and the table's prediction of it.
#[derive(Clone, Copy)]
pub(super) struct LegStart<'a> {
    pub t_s: f64,
    /// The table's time-to-go then (a pass-through table's includes its terminal cost).
    pub time_to_go_s: f64,
    /// The pass-through table that value came from (None: the policy's own).
    pass_table: Option<&'a Policy>,
    /// The leg's predicted time, made at its first decision (None until then; NaN: a
    /// pass-through plan that does not enter the circle): see [`Guidance::leg_start`].
    predicted_s: Option<f64>,
}

impl<'a> LegStart<'a> {
    /// A baseline's leg: its own estimate is its prediction.
    pub(super) fn baseline(t_s: f64, time_to_go_s: f64) -> Self {
        LegStart {
            t_s,
            time_to_go_s,
            pass_table: None,
            predicted_s: Some(time_to_go_s),
        }
    }

    /// The leg's prediction and its table's time-to-go at the start, for
    /// [`LegResult`]: with `entry`, a pass-through leg entered at (d, b, q), whose start
    /// value less its table's value at the entry stands in for a plan that did not enter.
    pub(super) fn prediction(&self, entry: Option<(f64, f64, usize)>) -> (f64, f64) {
        let p = match (
            self.predicted_s.filter(|p| p.is_finite()),
            self.pass_table,
            entry,
        ) {
            (Some(p), _, _) => p,
            (None, Some(t), Some((d, b, q))) => self.time_to_go_s - t.time_to_go(d, b, q),
            _ => self.time_to_go_s,
        };
        (p, self.time_to_go_s)
    }
}

impl<'a> Guidance<'a> {
    /// The active leg's start (set on its first step) and prediction, made at its first
    /// decision: the time until then (a maneuver begun on the leg before may still run)
    /// plus, from there, the pass-through table's plan to its circle ([`planned_entry_s`]:
    /// its value also holds the rest of the mission) or the hover table's time-to-go.
    /// `tables`: the table deciding now and the pass-through table among them.
    pub(super) fn leg_start(
        &mut self,
        est: &Estimate,
        (policy, pass_table): (&'a Policy, Option<&'a Policy>),
        pose: Pose,
        q: usize,
        leg: &Leg,
    ) -> LegStart<'a> {
        let (d, b) = pose.relative_goal(leg.north_m, leg.east_m);
        let start = *self.leg_start.get_or_insert(LegStart {
            t_s: est.t_s,
            time_to_go_s: policy.time_to_go(d, b, q),
            pass_table,
            predicted_s: None,
        });
        if start.predicted_s.is_some() || !matches!(self.phase, Phase::Coast) {
            return start;
        }
        let ahead = match start.pass_table {
            Some(t) => planned_entry_s(t, self.lib, pose, q, leg).unwrap_or(f64::NAN),
            None => policy.time_to_go(d, b, q),
        };
        let planned = LegStart {
            predicted_s: Some(est.t_s - start.t_s + ahead),
            ..start
        };
        self.leg_start = Some(planned);
        planned
    }
}

/// A pass-through table's prediction of its leg from `pose` in trim `q` (coasting, at a
/// decision): when its open-loop plan enters the table's circle around the leg's waypoint
/// (None: it does not within [`super::PLAN_LIMIT_S`]). The table's value at the start also
/// holds the rest of the mission (its terminal cost at the entry), so it is not the leg's
/// time.
fn planned_entry_s(table: &Policy, lib: &Library, pose: Pose, q: usize, leg: &Leg) -> Option<f64> {
    let goal = automaton::plan::Goal {
        north_m: leg.north_m,
        east_m: leg.east_m,
        radius_m: table.table.header.grid.radius_m,
    };
    automaton::plan::time_to_enter(table, lib, pose, q, goal, super::PLAN_LIMIT_S)
}
