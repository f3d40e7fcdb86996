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

/// Plans from `start` in trim position `trim` to hover within the goal's radius.
/// Gives up (reached = false) after `max_time_s` of planned time.
pub fn plan(
    policy: &Policy,
    lib: &Library,
    start: Pose,
    trim: usize,
    goal: Goal,
    max_time_s: f64,
) -> Plan {
    let Goal {
        north_m: goal_north_m,
        east_m: goal_east_m,
        radius_m,
    } = goal;
    let (d0, b0) = start.relative_goal(goal_north_m, goal_east_m);
    let table_time_s = policy.time_to_go(d0, b0, trim);
    let mut pose = start;
    let mut q = trim;
    let mut t = 0.0;
    let mut actions: Vec<PlannedAction> = Vec::new();
    let mut path = vec![(0.0, start)];
    let dt = policy.dt_s;
    let mut reached = false;
    // Maneuvers that started a round trip back to the same trim without coasting and
    // without moving (e.g. hover -> turn on the spot -> hover, 0.16 s). Near the goal the
    // interpolated table can value such a trip below its cost, and the policy would repeat
    // it for ever; they are left out until the vehicle coasts or moves.
    let mut tabu: Vec<usize> = Vec::new();
    let dd = policy.table.header.grid.dd_m;
    while t <= max_time_s {
        let (d, b) = pose.relative_goal(goal_north_m, goal_east_m);
        if q == lib.hover && d <= radius_m {
            reached = true;
            break;
        }
        let decision = policy.decide_excluding(d, b, q, &tabu);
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
                path.push((t + tk, next));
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
        path.push((t, pose));
    }
    Plan {
        actions,
        path,
        predicted_time_s: t,
        table_time_s,
        final_pose: pose,
        final_trim: q,
        reached,
    }
}
