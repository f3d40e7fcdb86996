//! Breaking near-ties by the rest of the mission (a rollout of the base policy, Bertsekas'
//! one-step look-ahead). Each leg's table values what follows its waypoint only through
//! its goal: the hover table as a stop, a pass-through member as the family's rounded
//! next leg (next distance 5/10/20/40 m, turns every 30 deg). Two actions whose values
//! lie within [`ROLLOUT_MARGIN_S`] are then equal as far as the table can tell, and on
//! ArduPilot's SITL which of them a flight takes is decided by a few centimetres: the
//! zigzag's first decision went either way over four flights, and the mission times
//! spread by 2.5 s. Here each of the two (the table's best and its runner-up, a different
//! maneuver) is flown open-loop on the automaton's mean motion (Eqs. 1-6): its own action,
//! then this leg and the next [`ROLLOUT_LEGS`] - 1 with the tables they are flown with
//! (`automaton::plan`, as `fly::align` plans the whole mission), and the quicker is taken.
//! Nothing is changed when the values are farther apart, so the policy is still the
//! table's (Eq. 7 or 15) wherever the table tells its actions apart. Off by default (`fly
//! --rollout`): on ArduPilot's SITL it changed the mean of 14 missions by -0.01 s [-1.84,
//! +1.76] and did not make the zigzag quicker (`docs/results.md`, stop 49).

use super::{Guidance, PLAN_LIMIT_S};
use automaton::frame::Pose;
use automaton::plan::{self, Goal};
use automaton::policy::{Choice, Decision};
use automaton::Policy;

/// Largest gap between the table's best value and its runner-up's for which the rest of
/// the mission decides, s.
pub const ROLLOUT_MARGIN_S: f64 = 0.5;
/// Legs a rollout plans: the active one and those after it, at most.
pub const ROLLOUT_LEGS: usize = 4;

/// The share of a waypoint's radius a rollout's plan has to enter: the pass-through
/// members' own circle (`pass_tables::PASS_CIRCLE_OF_RADIUS`). With the whole radius the
/// rollout took plans that graze the circle; on the SITL one of four zigzags then passed
/// its first waypoint 1.1 m off and circled it until the capture (`docs/results.md`, stop 49).
pub const ROLLOUT_CIRCLE_OF_RADIUS: f64 = crate::pass_tables::PASS_CIRCLE_OF_RADIUS;

impl<'a> Guidance<'a> {
    /// Break near-ties between a decision's best action and its runner-up by the rest of
    /// the mission (module doc). Off by default in the core; `fly` sets it.
    pub fn with_rollout(mut self, on: bool) -> Self {
        self.rollout = on;
        self
    }

    /// The open-loop plan of the legs `legs` from `start` in trim position `trim`, s: each
    /// leg with the table it is flown with (`Guidance::leg_table`), a pass-through one to
    /// the entry into the share `circle` of its radius and on to the end of the maneuver
    /// running there, the others to hover inside that share. None if a leg's plan does not
    /// get there, or without tables.
    pub fn plan_legs_s(
        &self,
        legs: std::ops::Range<usize>,
        start: Pose,
        trim: usize,
        circle: f64,
    ) -> Option<f64> {
        let (mut pose, mut trim, mut total) = (start, trim, 0.0);
        for k in legs.start..legs.end.min(self.legs.len()) {
            let (policy, passes) = self.leg_table(k, pose.north_m, pose.east_m)?;
            let (t, end, end_trim) = self.plan_leg(k, (policy, passes), pose, trim, circle)?;
            (pose, trim, total) = (end, end_trim, total + t);
        }
        Some(total)
    }

    /// Leg `k`'s plan with `policy` (passed through or not) from `pose` in trim `trim`, into
    /// the share `circle` of its radius: (time, end pose, end trim).
    fn plan_leg(
        &self,
        k: usize,
        (policy, passes): (&Policy, bool),
        pose: Pose,
        trim: usize,
        circle: f64,
    ) -> Option<(f64, Pose, usize)> {
        let leg = &self.legs[k];
        let goal = Goal {
            north_m: leg.north_m,
            east_m: leg.east_m,
            radius_m: circle * leg.radius_m,
        };
        if passes {
            let e = plan::enter(policy, self.lib, pose, trim, goal, PLAN_LIMIT_S)?;
            Some((e.end_s, e.end, e.end_trim))
        } else {
            let p = plan::plan(policy, self.lib, pose, trim, goal, PLAN_LIMIT_S);
            p.reached
                .then_some((p.predicted_time_s, p.final_pose, p.final_trim))
        }
    }

    /// The decision's best choice, or its runner-up when that is within
    /// [`ROLLOUT_MARGIN_S`] and its rollout is quicker. `policy` flies the active leg
    /// (`passes`: to the entry into its radius) from `pose` in trim `q`.
    pub(super) fn rollout_choice(
        &self,
        policy: &Policy,
        passes: bool,
        pose: Pose,
        q: usize,
        decision: &Decision,
    ) -> Choice {
        let best = decision.best;
        let Some(other) = decision
            .runner_up
            .filter(|r| self.rollout && r.time_to_go_s - best.time_to_go_s <= ROLLOUT_MARGIN_S)
        else {
            return best;
        };
        let value = |c: &Choice| self.choice_rollout_s(policy, passes, pose, q, c);
        match (value(&best), value(&other)) {
            (Some(a), Some(b)) if b < a => other,
            (None, Some(_)) => other,
            _ => best,
        }
    }

    /// Choice `c` (coast, then its maneuver) flown from `pose` in trim `q`, then the rest
    /// of the active leg and the legs after it up to [`ROLLOUT_LEGS`] in all, s.
    fn choice_rollout_s(
        &self,
        policy: &Policy,
        passes: bool,
        pose: Pose,
        q: usize,
        c: &Choice,
    ) -> Option<f64> {
        let m = policy.model.maneuvers.get(c.maneuver)?;
        let coasted = pose.apply(&policy.coast_motion(self.lib, q, c.coast_s));
        let end = coasted.apply(&m.mean);
        let action_s = c.coast_s + m.mean_duration_s;
        let (k, horizon) = (self.leg, self.leg + ROLLOUT_LEGS);
        let leg = &self.legs[k];
        let centre = (leg.north_m, leg.east_m);
        let xy = |p: &Pose| (p.north_m, p.east_m);
        let circle = ROLLOUT_CIRCLE_OF_RADIUS;
        let r = circle * leg.radius_m;
        let through = [(pose, coasted), (coasted, end)]
            .iter()
            .any(|(a, b)| plan::segment_distance(centre, xy(a), xy(b)) <= r);
        let rest = if passes && through {
            // The action itself passes the waypoint: the next leg starts at its end.
            self.plan_legs_s(k + 1..horizon, end, m.to, circle)?
        } else {
            let (t, after, trim) = self.plan_leg(k, (policy, passes), end, m.to, circle)?;
            t + self.plan_legs_s(k + 1..horizon, after, trim, circle)?
        };
        Some(action_s + rest)
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{lib, robust};
    use super::*;
    use crate::legs::Leg;

    /// A plan asked for a circle smaller than its table's goal (0.5 m here, the plan's 1 cm)
    /// stops at the table's goal: `ma-agent bench`'s 0.5 m stops, planned into 0.8 of them,
    /// indexed the at-goal decision's maneuver and panicked (so would a mission of 0.3 m
    /// radii, whose hover table's goal is at least 0.5 m, in `fly::align`).
    #[test]
    fn a_plan_into_a_circle_inside_the_tables_goal_stops_at_the_tables_goal() {
        let lib = lib();
        let policy = robust(&lib);
        let stop = Leg {
            north_m: 10.0,
            east_m: 0.0,
            alt_m: 10.0,
            radius_m: 0.5,
            hold_s: 0.0,
            pass_through: false,
        };
        let g = Guidance::new(&policy, &lib, vec![stop], 0.05);
        let start = Pose::new(0.0, 0.0, 0.0);
        let t = g.plan_legs_s(0..1, start, lib.hover, 0.02).expect("a plan");
        assert!(t > 0.0 && t < 30.0, "{t}");
    }

    /// Over a scan of states at the start of a two-stop mission, the rollout keeps the
    /// table's best action unless the runner-up is within the margin and its rollout is
    /// quicker, and it does change some near-ties (else it would do nothing).
    #[test]
    fn a_near_tie_goes_to_the_action_whose_rest_of_the_mission_is_quicker() {
        let lib = lib();
        let policy = robust(&lib);
        let stop = |north_m, east_m| Leg {
            north_m,
            east_m,
            alt_m: 10.0,
            radius_m: 1.0,
            hold_s: 0.0,
            pass_through: false,
        };
        let legs = vec![stop(20.0, 0.0), stop(20.0, 20.0)];
        let on = Guidance::new(&policy, &lib, legs.clone(), 0.05).with_rollout(true);
        let off = Guidance::new(&policy, &lib, legs, 0.05);
        let (mut ties, mut changed) = (0, 0);
        for q in 0..lib.trims.len() {
            for k in 0..24 {
                let heading_rad = k as f64 * std::f64::consts::PI / 12.0;
                for n in [0.0, 6.0, 12.0] {
                    let pose = Pose::new(n, -4.0, heading_rad);
                    let (d, b) = pose.relative_goal(20.0, 0.0);
                    let dec = policy.decide(d, b, q);
                    let best = dec.best;
                    assert_eq!(off.rollout_choice(&policy, false, pose, q, &dec), best);
                    let c = on.rollout_choice(&policy, false, pose, q, &dec);
                    let Some(r) = dec.runner_up else {
                        assert_eq!(c, best);
                        continue;
                    };
                    if r.time_to_go_s - best.time_to_go_s > ROLLOUT_MARGIN_S {
                        assert_eq!(c, best, "outside the margin the table decides");
                        continue;
                    }
                    ties += 1;
                    if c != best {
                        changed += 1;
                        assert_eq!(c, r);
                        let v = |c: &Choice| on.choice_rollout_s(&policy, false, pose, q, c);
                        assert!(v(&r).unwrap() < v(&best).unwrap_or(f64::INFINITY));
                    }
                }
            }
        }
        assert!(
            changed > 0 && changed < ties,
            "{changed} of {ties} near-ties changed"
        );
    }
}
