//! Open-loop planning: roll the policy forward on the automaton with the mean
//! parameters (Eqs. 1-6) from a start state to the goal, giving the action list, the
//! predicted path and the predicted time (the paper's Fig. 1).

use crate::frame::Pose;
use crate::library::Library;
use crate::policy::{Action, Policy};

/// One action of a plan, with the pose where it starts and ends.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedAction {
    pub action: Action,
    pub duration_s: f64,
    pub start: Pose,
    pub end: Pose,
    /// Trim position flown at the end of the action.
    pub trim_after: usize,
}

#[derive(Clone, Debug)]
pub struct Plan {
    pub actions: Vec<PlannedAction>,
    /// Poses along the plan, one per decision period while coasting and one at each
    /// maneuver end (maneuvers are drawn as straight segments, as in the paper).
    pub path: Vec<(f64, Pose)>,
    pub predicted_time_s: f64,
    pub table_time_s: f64,
    pub final_pose: Pose,
    pub final_trim: usize,
    pub reached: bool,
}

/// A waypoint to reach in hover.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Goal {
    pub north_m: f64,
    pub east_m: f64,
    pub radius_m: f64,
}

/// Whether the policy's open-loop plan from `start` (trim position `trim`) to `goal`
/// passes within `via.radius_m` of `via`: the test behind flying through an
/// intermediate waypoint on the way to the next one. Path segments are coast samples
/// (one per decision period) and maneuvers as straight segments, as in [`plan`]. Stops
/// early, false, once the plan has moved `give_up_m` beyond its closest approach to
/// `via`, or after `max_time_s` of planned time.
pub fn passes_via(
    policy: &Policy,
    lib: &Library,
    start: Pose,
    trim: usize,
    goal: Goal,
    via: Goal,
    max_time_s: f64,
) -> bool {
    let within_m = via.radius_m;
    let via = (via.north_m, via.east_m);
    let give_up_m = 2.0;
    let dist =
        |a: &Pose, b: &Pose| segment_distance(via, (a.north_m, a.east_m), (b.north_m, b.east_m));
    let mut closest = f64::INFINITY;
    let mut last = start;
    let mut passes = false;
    rollout(
        policy,
        lib,
        start,
        trim,
        goal,
        max_time_s,
        &mut |_, pose| {
            let d = dist(&last, &pose);
            last = pose;
            if d <= within_m {
                passes = true;
                return false;
            }
            closest = closest.min(d);
            d <= closest + give_up_m
        },
    );
    passes
}

/// When the policy's open-loop plan from `start` (trim position `trim`) first enters the
/// circle of `goal` (its `radius_m`), in any trim, s of planned time: a pass-through
/// table's own prediction of its leg (its goal is that entry). Path segments as in
/// [`plan`], the entry interpolated along the segment that crosses the circle; None when
/// the plan does not enter it within `max_time_s`.
pub fn time_to_enter(
    policy: &Policy,
    lib: &Library,
    start: Pose,
    trim: usize,
    goal: Goal,
    max_time_s: f64,
) -> Option<f64> {
    enter(policy, lib, start, trim, goal, max_time_s).map(|e| e.entry_s)
}

/// Where [`time_to_enter`]'s plan enters the goal's circle and how it goes on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Entry {
    /// When the plan enters the circle, s of planned time.
    pub entry_s: f64,
    /// When the action running at the entry ends (a maneuver finishes first), s, and
    /// the pose and trim position it ends in: where the next leg starts.
    pub end_s: f64,
    pub end: Pose,
    pub end_trim: usize,
}

/// [`time_to_enter`] with the state the plan is in once the action running at the entry
/// has ended (the start of the next leg of a pass-through waypoint).
pub fn enter(
    policy: &Policy,
    lib: &Library,
    start: Pose,
    trim: usize,
    goal: Goal,
    max_time_s: f64,
) -> Option<Entry> {
    let centre = (goal.north_m, goal.east_m);
    if (start.north_m - centre.0).hypot(start.east_m - centre.1) <= goal.radius_m {
        return Some(Entry {
            entry_s: 0.0,
            end_s: 0.0,
            end: start,
            end_trim: trim,
        });
    }
    let (mut last_t, mut last) = (0.0, (start.north_m, start.east_m));
    let mut entry = None;
    let r = rollout(
        policy,
        lib,
        start,
        trim,
        goal,
        max_time_s,
        &mut |t, pose| {
            let here = (pose.north_m, pose.east_m);
            if let Some(s) = segment_entry(centre, goal.radius_m, last, here) {
                entry = Some(last_t + s * (t - last_t));
                return false;
            }
            (last_t, last) = (t, here);
            true
        },
    );
    entry.map(|entry_s| Entry {
        entry_s,
        end_s: r.time_s,
        end: r.pose,
        end_trim: r.trim,
    })
}

/// The first fraction s in [0, 1] of the segment a-b inside the circle of radius `r`
/// about `p` (a outside it), None if the segment stays outside.
fn segment_entry(p: (f64, f64), r: f64, a: (f64, f64), b: (f64, f64)) -> Option<f64> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (fx, fy) = (a.0 - p.0, a.1 - p.1);
    let aa = dx * dx + dy * dy;
    let c = fx * fx + fy * fy - r * r;
    if c <= 0.0 {
        return Some(0.0);
    }
    if aa == 0.0 {
        return None;
    }
    let bb = 2.0 * (fx * dx + fy * dy);
    let disc = bb * bb - 4.0 * aa * c;
    if disc < 0.0 {
        return None;
    }
    let s = (-bb - disc.sqrt()) / (2.0 * aa);
    (0.0..=1.0).contains(&s).then_some(s)
}

/// Distance from `p` to the segment a-b.
pub fn segment_distance(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len_sq = dx * dx + dy * dy;
    let t = if len_sq > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len_sq).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p.0 - a.0 - t * dx).hypot(p.1 - a.1 - t * dy)
}

/// Plans from `start` in trim position `trim` to hover within the goal's radius (or the
/// table's own goal, where its radius is the wider: the policy stops there). Gives up
/// (reached = false) after `max_time_s` of planned time.
pub fn plan(
    policy: &Policy,
    lib: &Library,
    start: Pose,
    trim: usize,
    goal: Goal,
    max_time_s: f64,
) -> Plan {
    let mut path = vec![(0.0, start)];
    let r = rollout(
        policy,
        lib,
        start,
        trim,
        goal,
        max_time_s,
        &mut |t, pose| {
            path.push((t, pose));
            true
        },
    );
    let (d0, b0) = start.relative_goal(goal.north_m, goal.east_m);
    Plan {
        actions: r.actions,
        path,
        predicted_time_s: r.time_s,
        table_time_s: policy.time_to_go(d0, b0, trim),
        final_pose: r.pose,
        final_trim: r.trim,
        reached: r.reached,
    }
}

struct Rollout {
    actions: Vec<PlannedAction>,
    time_s: f64,
    pose: Pose,
    trim: usize,
    reached: bool,
}

/// Rolls the policy forward, calling `visit(t, pose)` at every path point (see
/// [`Plan::path`]); stops when `visit` returns false.
fn rollout(
    policy: &Policy,
    lib: &Library,
    start: Pose,
    trim: usize,
    goal: Goal,
    max_time_s: f64,
    visit: &mut dyn FnMut(f64, Pose) -> bool,
) -> Rollout {
    let Goal {
        north_m: goal_north_m,
        east_m: goal_east_m,
        radius_m,
    } = goal;
    let mut pose = start;
    let mut q = trim;
    let mut t = 0.0;
    let mut actions: Vec<PlannedAction> = Vec::new();
    let dt = policy.dt_s;
    let mut reached = false;
    // Maneuvers that started a round trip back to the same trim without coasting and
    // without moving (e.g. hover -> turn on the spot -> hover, 0.16 s). Near the goal the
    // interpolated table can value such a trip below its cost, and the policy would repeat
    // it for ever; they are left out until the vehicle coasts or moves.
    let mut tabu: Vec<usize> = Vec::new();
    let dd = policy.table.header.grid.dd_m;
    'plan: while t <= max_time_s {
        let (d, b) = pose.relative_goal(goal_north_m, goal_east_m);
        if q == lib.hover && d <= radius_m {
            reached = true;
            break;
        }
        let decision = policy.decide_excluding(d, b, q, &tabu);
        if decision.at_goal {
            // The table's own goal (its radius may be wider than the one asked for): the
            // policy has nothing more to do here.
            reached = true;
            break;
        }
        if !decision.best.time_to_go_s.is_finite() {
            break;
        }
        // The action (tau, p): coast tau (drawn every decision period), then maneuver p.
        let tau = decision.best.coast_s;
        if tau > 0.0 {
            let start_pose = pose;
            let steps = (tau / dt).ceil().max(1.0) as usize;
            for k in 1..=steps {
                let tk = (k as f64 * dt).min(tau);
                let next = start_pose.apply(&policy.coast_motion(lib, q, tk));
                if !visit(t + tk, next) {
                    pose = next;
                    t += tk;
                    break 'plan;
                }
            }
            let end = start_pose.apply(&policy.coast_motion(lib, q, tau));
            actions.push(PlannedAction {
                action: Action::Coast { trim: q },
                duration_s: tau,
                start: start_pose,
                end,
                trim_after: q,
            });
            pose = end;
            t += tau;
        }
        let maneuver = decision.best.maneuver;
        let m = &policy.model.maneuvers[maneuver];
        let next = pose.apply(&m.mean);
        if tau > 0.0 {
            tabu.clear();
        }
        if let Some(PlannedAction {
            action: Action::Maneuver { maneuver: first },
            start,
            ..
        }) = actions.last()
        {
            let moved = (next.north_m - start.north_m).hypot(next.east_m - start.east_m);
            if tau == 0.0 && m.to == lib.from_of(*first) && moved < dd {
                tabu.push(*first);
            } else if moved >= dd {
                tabu.clear();
            }
        }
        actions.push(PlannedAction {
            action: Action::Maneuver { maneuver },
            duration_s: m.mean_duration_s,
            start: pose,
            end: next,
            trim_after: m.to,
        });
        pose = next;
        q = m.to;
        t += m.mean_duration_s;
        if !visit(t, pose) {
            break;
        }
    }
    Rollout {
        actions,
        time_s: t,
        pose,
        trim: q,
        reached,
    }
}

#[cfg(test)]
mod tests {
    use super::segment_entry;

    #[test]
    fn a_segment_enters_a_circle_where_it_first_crosses_it() {
        // Along the x axis through a unit circle at (5, 0): in at x = 4, 40 % along.
        let s = segment_entry((5.0, 0.0), 1.0, (0.0, 0.0), (10.0, 0.0)).unwrap();
        assert!((s - 0.4).abs() < 1e-12, "{s}");
        // Grazing 0.5 off the centre: in where x = 5 - sqrt(0.75).
        let s = segment_entry((5.0, 0.5), 1.0, (0.0, 0.0), (10.0, 0.0)).unwrap();
        assert!((s * 10.0 - (5.0 - 0.75f64.sqrt())).abs() < 1e-9, "{s}");
        // Passing 1.5 off, stopping short, pointing away, or standing still: never in.
        assert_eq!(
            segment_entry((5.0, 1.5), 1.0, (0.0, 0.0), (10.0, 0.0)),
            None
        );
        assert_eq!(segment_entry((5.0, 0.0), 1.0, (0.0, 0.0), (3.0, 0.0)), None);
        assert_eq!(
            segment_entry((5.0, 0.0), 1.0, (0.0, 0.0), (-3.0, 0.0)),
            None
        );
        assert_eq!(segment_entry((5.0, 0.0), 1.0, (0.0, 0.0), (0.0, 0.0)), None);
        // Starting inside: at once.
        assert_eq!(
            segment_entry((0.5, 0.0), 1.0, (0.0, 0.0), (9.0, 0.0)),
            Some(0.0)
        );
    }
}
