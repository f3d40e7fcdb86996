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
    while t <= max_time_s {
        let (d, b) = pose.relative_goal(goal_north_m, goal_east_m);
        if q == lib.hover && d <= radius_m {
            reached = true;
            break;
        }
        let decision = policy.decide(d, b, q);
        if !decision.best.time_to_go_s.is_finite() {
            break;
        }
        match decision.best.action {
            Action::Coast { trim } => {
                let next = pose.apply(&policy.coast_motion(lib, trim, dt));
                match actions.last_mut() {
                    Some(last) if last.action == decision.best.action => {
                        last.duration_s += dt;
                        last.end = next;
                    }
                    _ => actions.push(PlannedAction {
                        action: decision.best.action,
                        duration_s: dt,
                        start: pose,
                        end: next,
                        trim_after: q,
                    }),
                }
                pose = next;
                t += dt;
            }
            Action::Maneuver { maneuver } => {
                let m = &policy.model.maneuvers[maneuver];
                let next = pose.apply(&m.mean);
                actions.push(PlannedAction {
                    action: decision.best.action,
                    duration_s: m.mean_duration_s,
                    start: pose,
                    end: next,
                    trim_after: m.to,
                });
                pose = next;
                q = m.to;
                t += m.mean_duration_s;
            }
        }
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
