//! The guard against no-progress round trips of short maneuvers.

use automaton::Library;

/// Guard against no-progress round trips, the closed-loop form of the open-loop planner's
/// rule (`automaton::plan`). Maneuvers between hover and the turns on the spot last under
/// 0.1 s; near a heading or a position where the interpolated table values two such short
/// maneuvers below their cost, the policy can run "hover -> turn -> hover" back to back
/// for ever and never move. When a maneuver returns to the trim the previous one left,
/// without coasting in between, and the vehicle moved less than one distance step, the
/// first maneuver is banned (`Policy::decide_avoiding`) until the vehicle has moved one
/// distance step or turned one bearing step from where the ban was set, or the leg changes.
///
/// Committing to the banned decision's whole coast instead (as the planner does) was
/// tried and is worse: the coasting steps of the turns on the spot are two bearing cells,
/// and the vehicle then swings across the goal's bearing for ever (measured with
/// `ma-agent eval --scenario random`: 172/200 robust flights reached, against 200/200).
#[derive(Default)]
pub(super) struct RoundTripGuard {
    /// The last maneuver started, and the pose (north, east, heading) at its start.
    last: Option<(usize, [f64; 3])>,
    /// Whether the vehicle coasted since that maneuver ended.
    pub(super) coasted: bool,
    pub(super) banned: Vec<usize>,
    anchor: [f64; 3],
}

impl RoundTripGuard {
    pub(super) fn clear(&mut self) {
        *self = Self::default();
    }

    /// Lifts the ban once the vehicle made progress.
    pub(super) fn release(&mut self, pose: [f64; 3], dd_m: f64, bearing_step_rad: f64) {
        if self.banned.is_empty() {
            return;
        }
        let moved = (pose[0] - self.anchor[0]).hypot(pose[1] - self.anchor[1]);
        let turned = automaton::frame::wrap_pi(pose[2] - self.anchor[2]).abs();
        if moved >= dd_m || turned >= bearing_step_rad {
            self.banned.clear();
        }
    }

    /// Records the start of maneuver `p`; bans the previous one if this closes a
    /// no-progress round trip.
    pub(super) fn started(&mut self, lib: &Library, p: usize, pose: [f64; 3], dd_m: f64) {
        if let Some((first, at)) = self.last {
            let moved = (pose[0] - at[0]).hypot(pose[1] - at[1]);
            if !self.coasted && lib.to_of(p) == lib.from_of(first) && moved < dd_m {
                if !self.banned.contains(&first) {
                    self.banned.push(first);
                }
                self.anchor = at;
            }
        }
        self.last = Some((p, pose));
        self.coasted = false;
    }
}
