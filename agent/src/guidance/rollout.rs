//! Breaking near-ties by what follows the waypoint: a rollout of the base policy
//! (Bertsekas' one-step look-ahead), truncated at the next waypoint, with the next leg's
//! table as its cost-to-go. Each leg's table values what follows its waypoint only through
//! its goal: the hover table as a stop, a pass-through member as the family's rounded
//! next leg (next distance 5/10/20/40 m, turns every 30 deg) entered heading along the leg
//! (`cost_tables::passthrough`), so an entry already turned away from the next leg counts
//! as one along it. Two actions whose values lie within [`ROLLOUT_MARGIN_S`] are then equal
//! as far as the table can tell. Here each of the two (the table's best and its runner-up,
//! a different maneuver) is flown open-loop on the automaton's mean motion (Eqs. 1-6): its
//! own action, then the rest of the active leg with its table (`automaton::plan`) into its
//! circle and to the end of the maneuver running there; through a pass-through waypoint the
//! next leg's table values the rest from that pose, its true heading included. The quicker
//! is taken, only in hover on a pass-through leg and where the two plans leave the circle
//! headed [`ROLLOUT_ENTRY_APART_RAD`] or more apart: at speed, or between entries alike, the
//! nominal plan beat the robust table's margin into near misses on the SITL (2 captures in
//! 12 missions each way, `docs/results.md`, stop 51). Nothing is changed when the values are
//! farther apart, so the policy is still the table's (Eq. 7 or 15) wherever the table tells
//! its actions apart.
//!
//! The zigzag's first decision on `ardupilot-heli` (course +11.3 deg, hover): maneuver 209
//! (table 10.91 s) enters the first circle at 3.63 s heading 56 deg, turned away from the
//! second leg, which then takes 13.36 s by its table; 115 (11.01 s) enters at 4.32 s heading
//! 11 deg, then 11.72 s: 16.99 against 16.04 s. Flown on the SITL, flights that began with
//! 209 took 22.25-22.90 s, with 115 20.15-21.80 s. Until stop 51 the rollout planned four
//! legs open-loop; chained decisions made one start's plans differ by 2 s for 0.1 deg of
//! course (stop 50) and it changed nothing measurable (stop 49).

use super::{Guidance, PLAN_LIMIT_S};
use automaton::frame::Pose;
use automaton::plan::{self, Goal};
use automaton::policy::{Choice, Decision};
use automaton::Policy;

/// Largest gap between the table's best value and its runner-up's for which the rest of
/// the mission decides, s.
pub const ROLLOUT_MARGIN_S: f64 = 0.5;
/// Least difference between the headings in which the two plans leave the waypoint's
/// circle for the rollout to decide, rad (20 deg): where they leave it alike, the table's
/// heading-blind terminal values them alike too, and its robust value (Eq. 15) stands.
pub const ROLLOUT_ENTRY_APART_RAD: f64 = 20.0 * std::f64::consts::PI / 180.0;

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
    /// [`ROLLOUT_MARGIN_S`], the two plans leave the active leg's pass-through circle
    /// headed at least [`ROLLOUT_ENTRY_APART_RAD`] apart, and the runner-up's rollout is
    /// quicker. `policy` flies the active leg (`passes`: to the entry into its radius)
    /// from `pose` in trim `q`. A stop, or a decision out of hover, is the table's.
    pub(super) fn rollout_choice(
        &self,
        policy: &Policy,
        passes: bool,
        pose: Pose,
        q: usize,
        decision: &Decision,
    ) -> Choice {
        let best = decision.best;
        let Some(other) = decision.runner_up.filter(|r| {
            self.rollout
                && passes
                && q == self.lib.hover
                && r.time_to_go_s - best.time_to_go_s <= ROLLOUT_MARGIN_S
        }) else {
            return best;
        };
        let value = |c: &Choice| self.choice_rollout_s(policy, pose, q, c);
        match (value(&best), value(&other)) {
            (Some((a, ha)), Some((b, hb)))
                if b < a && automaton::frame::wrap_pi(ha - hb).abs() >= ROLLOUT_ENTRY_APART_RAD =>
            {
                other
            }
            (None, Some(_)) => other,
            _ => best,
        }
    }

    /// Choice `c` (coast, then its maneuver) flown from `pose` in trim `q` through the
    /// active leg's pass-through waypoint: (the time to the end of the maneuver running at
    /// the entry into its circle plus the next leg's table from there, s; the heading
    /// there, rad). A truncated rollout (module doc).
    fn choice_rollout_s(
        &self,
        policy: &Policy,
        pose: Pose,
        q: usize,
        c: &Choice,
    ) -> Option<(f64, f64)> {
        let m = policy.model.maneuvers.get(c.maneuver)?;
        let coasted = pose.apply(&policy.coast_motion(self.lib, q, c.coast_s));
        let end = coasted.apply(&m.mean);
        let action_s = c.coast_s + m.mean_duration_s;
        let k = self.leg;
        let leg = &self.legs[k];
        let centre = (leg.north_m, leg.east_m);
        let xy = |p: &Pose| (p.north_m, p.east_m);
        let circle = ROLLOUT_CIRCLE_OF_RADIUS;
        let r = circle * leg.radius_m;
        let through = [(pose, coasted), (coasted, end)]
            .iter()
            .any(|(a, b)| plan::segment_distance(centre, xy(a), xy(b)) <= r);
        let (t, after, trim) = if through {
            // The action itself passes the waypoint: the next leg starts at its end.
            (0.0, end, m.to)
        } else {
            self.plan_leg(k, (policy, true), end, m.to, circle)?
        };
        let rest_s = self.leg_value_s(k + 1, after, trim)?;
        Some((action_s + t + rest_s, after.heading_rad))
    }

    /// Leg `k`'s table value from `pose` in trim `trim`, s (0 past the last leg): the
    /// time-to-go the leg is flown by, the rest of the mission after it included.
    fn leg_value_s(&self, k: usize, pose: Pose, trim: usize) -> Option<f64> {
        let Some(leg) = self.legs.get(k) else {
            return Some(0.0);
        };
        let (policy, _) = self.leg_table(k, pose.north_m, pose.east_m)?;
        let (d, b) = pose.relative_goal(leg.north_m, leg.east_m);
        Some(policy.time_to_go(d, b, trim)).filter(|t| t.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::super::aim_tests::leg;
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

    /// Over a scan of states at the start of a mission that passes through its first
    /// waypoint, the rollout keeps the table's best action unless the runner-up is within
    /// the margin, leaves the circle headed apart and its rollout is quicker, and it does
    /// change some near-ties (else it would do nothing); at a stop it changes none.
    #[test]
    fn a_near_tie_goes_to_the_action_whose_rest_of_the_mission_is_quicker() {
        let lib = lib();
        let policy = robust(&lib);
        let pass_table = robust(&lib);
        for pass_through in [false, true] {
            let wp = |north_m, east_m| Leg {
                pass_through,
                ..leg(north_m, east_m)
            };
            let legs = vec![wp(20.0, 0.0), wp(20.0, 20.0)];
            let core = |rollout: bool| {
                let g = Guidance::new(&policy, &lib, legs.clone(), 0.05).with_rollout(rollout);
                if pass_through {
                    g.with_pass_tables(vec![Some(&pass_table), None])
                } else {
                    g
                }
            };
            let (on, off) = (core(true), core(false));
            let (table, passes) = if pass_through {
                (&pass_table, true)
            } else {
                (&policy, false)
            };
            let (mut ties, mut changed) = (0, 0);
            for q in 0..lib.trims.len() {
                for k in 0..24 {
                    let heading_rad = k as f64 * std::f64::consts::PI / 12.0;
                    for n in [0.0, 6.0, 12.0] {
                        let pose = Pose::new(n, -4.0, heading_rad);
                        let (d, b) = pose.relative_goal(20.0, 0.0);
                        let dec = table.decide(d, b, q);
                        let best = dec.best;
                        assert_eq!(off.rollout_choice(table, passes, pose, q, &dec), best);
                        let c = on.rollout_choice(table, passes, pose, q, &dec);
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
                            let v = |c: &Choice| on.choice_rollout_s(table, pose, q, c);
                            let (tr, hr) = v(&r).unwrap();
                            if let Some((tb, hb)) = v(&best) {
                                assert!(tr < tb, "{tr} {tb}");
                                let apart = automaton::frame::wrap_pi(hr - hb).abs();
                                assert!(apart >= ROLLOUT_ENTRY_APART_RAD, "{apart}");
                            }
                        }
                    }
                }
            }
            if pass_through {
                assert!(
                    changed > 0 && changed < ties,
                    "{changed} of {ties} near-ties changed"
                );
            } else {
                assert_eq!(changed, 0, "a stop is the table's to decide");
            }
        }
    }
}
