//! The guidance core: the paper's online policy over a list of waypoints. Pure and
//! synchronous: fed timestamped state estimates, it returns the velocity-control-system
//! command to send and what it decided. The MAVLink link is an adapter around it.
//!
//! Per control step, for the active waypoint (a "leg"):
//! - while a maneuver runs, command its end trim until T_p has passed (a maneuver is not
//!   aborted), then the current trim is to(p);
//! - in hover within the leg's radius the waypoint is reached (hold, then the next leg);
//! - otherwise decide the action (tau, p) from the table (`automaton::Policy::decide`:
//!   Eq. 15 for a robust table, Eq. 7 for a nominal one): coast (command the current trim)
//!   while tau is at least one control period, else start maneuver p.
//!
//! A guard against no-progress round trips (`RoundTripGuard`) bans, for a while, a short
//! maneuver that keeps being undone by the next one. At start the current trim is the
//! library trim nearest to the measured velocity and turn rate. Altitude is held at the
//! leg's altitude by the autopilot, as in the paper.

use crate::wpnav::WpnavParams;
use automaton::frame::Pose;
use automaton::{Library, Policy};

/// One waypoint to reach in hover, in metres from home (NED), altitude up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Leg {
    pub north_m: f64,
    pub east_m: f64,
    pub alt_m: f64,
    pub radius_m: f64,
    pub hold_s: f64,
    /// Pass-through rule: an intermediate waypoint (not the last leg) flagged so is reached
    /// on entering its radius in any trim, and the flight goes on to the next leg without
    /// stopping (a running maneuver finishes first). ArduCopter likewise does not stop at a
    /// waypoint without a delay. The last leg, and legs with a hold time, end in hover.
    pub pass_through: bool,
}

/// A state estimate in vehicle time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    pub t_s: f64,
    pub north_m: f64,
    pub east_m: f64,
    pub alt_m: f64,
    /// Heading, rad, clockwise from north.
    pub heading_rad: f64,
    /// Velocity in the heading frame (forward, right), m/s, and turn rate, rad/s.
    pub u_m_s: f64,
    pub v_m_s: f64,
    pub r_rad_s: f64,
}

/// The command to the velocity control system.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setpoint {
    pub u_m_s: f64,
    pub v_m_s: f64,
    pub alt_m: f64,
    pub r_rad_s: f64,
}

/// What the core is doing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Activity {
    Coast {
        trim_id: u32,
    },
    Maneuver {
        maneuver_id: u32,
        until_s: f64,
    },
    Holding {
        until_s: f64,
    },
    /// The pursuit baseline is flying.
    Pursuit,
    /// The ArduPilot-like waypoint-navigation baseline is flying.
    Wpnav,
    Done,
}

impl Activity {
    /// In words, for progress lines: times relative to `now_s` (the estimate's clock).
    pub fn describe(&self, lib: &Library, now_s: f64) -> String {
        match *self {
            Activity::Coast { trim_id } => {
                let what = lib
                    .trim_index(trim_id)
                    .map_or("?", |q| lib.trims[q].description.as_str());
                format!("coasting in trim {trim_id} ({what})")
            }
            Activity::Maneuver {
                maneuver_id,
                until_s,
            } => {
                let what = lib
                    .maneuver_index(maneuver_id)
                    .map_or("?", |p| lib.maneuvers[p].description.as_str());
                format!(
                    "maneuver {maneuver_id} ({what}), {:.1} s left",
                    (until_s - now_s).max(0.0)
                )
            }
            Activity::Holding { until_s } => {
                format!("holding, {:.1} s left", (until_s - now_s).max(0.0))
            }
            Activity::Pursuit => "pursuit".into(),
            Activity::Wpnav => "waypoint navigation (ArduPilot-like)".into(),
            Activity::Done => "done".into(),
        }
    }
}

/// Pursuit baseline: heading gain (1/s), turn-rate limit, alignment before flying forward,
/// and the deceleration it plans its stop with (the velocity loop stops from 3 m/s in about
/// 4 s, so 0.5 m/s^2 leaves margin).
pub const PURSUIT_YAW_GAIN: f64 = 1.0;
pub const PURSUIT_RATE_RAD_S: f64 = 0.6;
pub const PURSUIT_ALIGN_RAD: f64 = 0.5;
pub const PURSUIT_DECEL_M_S2: f64 = 0.5;

/// A finished leg.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegResult {
    pub index: usize,
    pub flown_time_s: f64,
    /// The table's time-to-go when the leg started.
    pub predicted_time_s: f64,
    pub error_m: f64,
}

/// One step's result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Output {
    pub setpoint: Setpoint,
    pub activity: Activity,
    /// Active leg (index), distance to it and the table's expected time-to-go.
    pub leg: usize,
    pub distance_m: f64,
    pub time_to_go_s: f64,
    /// Set on the step a leg was reached.
    pub reached: Option<LegResult>,
}

enum Phase {
    Coast,
    /// `after_s`: the table's time-to-go from the maneuver's expected end state (the
    /// decision's value less T_p), so the time-to-go counts down through the maneuver.
    Maneuver {
        p: usize,
        until_s: f64,
        after_s: f64,
    },
    Holding {
        until_s: f64,
    },
}

/// The core's state.
pub struct Guidance<'a> {
    /// None: a baseline (see [`Guidance::pursuit`], [`Guidance::wpnav`]).
    policy: Option<&'a Policy>,
    /// With no policy: the ArduPilot-like baseline's parameters, else pursuit.
    wpnav: Option<WpnavParams>,
    lib: &'a Library,
    legs: Vec<Leg>,
    leg: usize,
    trim: Option<usize>,
    phase: Phase,
    dt_s: f64,
    leg_start: Option<(f64, f64)>,
    guard: RoundTripGuard,
    /// Deciding for the next waypoint while passing through the active one (see
    /// [`Guidance::aim_through`]).
    aiming_next: bool,
    /// Per leg: its pass-through table, if built (see [`Guidance::with_pass_tables`]).
    pass_tables: Vec<Option<&'a Policy>>,
    /// A leg was reached in this step: the next one, even if already inside its radius,
    /// is reached on the next step, so that every step reports at most one (`Output::
    /// reached`) and none is lost.
    reached_this_step: bool,
}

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
struct RoundTripGuard {
    /// The last maneuver started, and the pose (north, east, heading) at its start.
    last: Option<(usize, [f64; 3])>,
    /// Whether the vehicle coasted since that maneuver ended.
    coasted: bool,
    banned: Vec<usize>,
    anchor: [f64; 3],
}

impl RoundTripGuard {
    fn clear(&mut self) {
        *self = Self::default();
    }

    /// Lifts the ban once the vehicle made progress.
    fn release(&mut self, pose: [f64; 3], dd_m: f64, bearing_step_rad: f64) {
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
    fn started(&mut self, lib: &Library, p: usize, pose: [f64; 3], dd_m: f64) {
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

impl<'a> Guidance<'a> {
    /// `dt_s` is the control period: coasting shorter than that starts the maneuver now.
    pub fn new(policy: &'a Policy, lib: &'a Library, legs: Vec<Leg>, dt_s: f64) -> Self {
        Self {
            policy: Some(policy),
            wpnav: None,
            lib,
            legs,
            leg: 0,
            trim: None,
            phase: Phase::Coast,
            dt_s,
            leg_start: None,
            guard: RoundTripGuard::default(),
            aiming_next: false,
            pass_tables: Vec::new(),
            reached_this_step: false,
        }
    }

    /// The conventional baseline the paper's method is compared with: turn toward the goal
    /// (on the spot while it is more than [`PURSUIT_ALIGN_RAD`] off the nose), fly at it at the
    /// fastest forward trim speed, slow down so as to stop at it (deceleration
    /// [`PURSUIT_DECEL_M_S2`]), hover. Reached inside the radius at under 0.2 m/s.
    pub fn pursuit(lib: &'a Library, legs: Vec<Leg>, dt_s: f64) -> Self {
        Self {
            policy: None,
            wpnav: None,
            lib,
            legs,
            leg: 0,
            trim: None,
            phase: Phase::Coast,
            dt_s,
            leg_start: None,
            guard: RoundTripGuard::default(),
            aiming_next: false,
            pass_tables: Vec::new(),
            reached_this_step: false,
        }
    }

    /// Pass-through tables, one per leg (None: the leg uses the hover table): a leg with
    /// one decides with it (goal: enter the circle, valued by the rest of the mission,
    /// `cost_tables::passthrough`) instead of looking ahead with the hover table.
    pub fn with_pass_tables(mut self, tables: Vec<Option<&'a Policy>>) -> Self {
        self.pass_tables = tables;
        self
    }

    fn pass_table(&self) -> Option<&'a Policy> {
        self.pass_tables.get(self.leg).copied().flatten()
    }

    /// The ArduPilot-like waypoint-navigation baseline (`crate::wpnav`).
    pub fn wpnav(lib: &'a Library, legs: Vec<Leg>, dt_s: f64, params: WpnavParams) -> Self {
        let mut g = Self::pursuit(lib, legs, dt_s);
        g.wpnav = Some(params);
        g
    }

    fn wpnav_step(&mut self, est: &Estimate, p: WpnavParams) -> Output {
        let leg = self.legs[self.leg];
        let pose = Pose::new(est.north_m, est.east_m, est.heading_rad);
        let (d, b) = pose.relative_goal(leg.north_m, leg.east_m);
        let (t0, predicted) = *self.leg_start.get_or_insert((est.t_s, d / p.speed_m_s));
        if let Phase::Holding { until_s } = self.phase {
            return self.hold(est, d, until_s);
        }
        let passes = self.passes();
        let speed = est.u_m_s.hypot(est.v_m_s);
        if !self.reached_this_step
            && ((passes && d <= p.radius_m.max(leg.radius_m))
                || (!passes && d <= leg.radius_m && speed < 0.2))
        {
            return self.reach(est, d, t0, predicted);
        }
        let turn = passes.then(|| {
            let next = self.legs[self.leg + 1];
            let (prev_n, prev_e) = (est.north_m, est.east_m);
            let inbound = (leg.east_m - prev_e).atan2(leg.north_m - prev_n);
            let outbound = (next.east_m - leg.east_m).atan2(next.north_m - leg.north_m);
            automaton::frame::wrap_pi(outbound - inbound)
        });
        let arrive = crate::wpnav::corner_speed_m_s(&p, turn);
        let v_side = self
            .lib
            .trims
            .iter()
            .map(|t| t.v_cmd.abs())
            .fold(0.0, f64::max);
        let (u, v, r) = crate::wpnav::setpoint(&p, d, b, arrive, v_side);
        Output {
            setpoint: Setpoint {
                u_m_s: u,
                v_m_s: v,
                alt_m: leg.alt_m,
                r_rad_s: r,
            },
            activity: Activity::Wpnav,
            leg: self.leg,
            distance_m: d,
            time_to_go_s: d / p.speed_m_s,
            reached: None,
        }
    }

    fn pursuit_step(&mut self, est: &Estimate) -> Output {
        let leg = self.legs[self.leg];
        let pose = Pose::new(est.north_m, est.east_m, est.heading_rad);
        let (d, b) = pose.relative_goal(leg.north_m, leg.east_m);
        let speed = est.u_m_s.hypot(est.v_m_s);
        let v_max = self.lib.max_speed_m_s().min(3.0);
        let eta = d / v_max + b.abs() / PURSUIT_RATE_RAD_S;
        let (t0, predicted) = *self.leg_start.get_or_insert((est.t_s, eta));
        if let Phase::Holding { until_s } = self.phase {
            return self.hold(est, d, until_s);
        }
        if d <= leg.radius_m && (speed < 0.2 || self.passes()) && !self.reached_this_step {
            return self.reach(est, d, t0, predicted);
        }
        let r = (PURSUIT_YAW_GAIN * b).clamp(-PURSUIT_RATE_RAD_S, PURSUIT_RATE_RAD_S);
        let u = if b.abs() > PURSUIT_ALIGN_RAD || d < 0.5 * leg.radius_m {
            0.0
        } else {
            v_max.min((2.0 * PURSUIT_DECEL_M_S2 * (d - 0.5 * leg.radius_m)).sqrt()) * b.cos()
        };
        Output {
            setpoint: Setpoint {
                u_m_s: u,
                v_m_s: 0.0,
                alt_m: leg.alt_m,
                r_rad_s: if d < leg.radius_m { 0.0 } else { r },
            },
            activity: Activity::Pursuit,
            leg: self.leg,
            distance_m: d,
            time_to_go_s: eta,
            reached: None,
        }
    }

    /// The leg is reached: record it, then hold or go on to the next leg.
    fn reach(&mut self, est: &Estimate, d: f64, t0: f64, predicted: f64) -> Output {
        let leg = self.legs[self.leg];
        let result = LegResult {
            index: self.leg,
            flown_time_s: est.t_s - t0,
            predicted_time_s: predicted,
            error_m: d,
        };
        if leg.hold_s > 0.0 {
            self.phase = Phase::Holding {
                until_s: est.t_s + leg.hold_s,
            };
        } else {
            self.leg += 1;
            self.leg_start = None;
            self.guard.clear();
            self.aiming_next = false;
        }
        self.reached_this_step = true;
        let mut out = self.step_inner(est);
        out.reached = Some(result);
        out
    }

    /// Hover at a reached waypoint until the hold ends, then the next leg.
    fn hold(&mut self, est: &Estimate, d: f64, until_s: f64) -> Output {
        if est.t_s < until_s {
            let alt_m = self.legs[self.leg].alt_m;
            return Output {
                setpoint: Setpoint {
                    u_m_s: 0.0,
                    v_m_s: 0.0,
                    alt_m,
                    r_rad_s: 0.0,
                },
                activity: Activity::Holding { until_s },
                leg: self.leg,
                distance_m: d,
                time_to_go_s: 0.0,
                reached: None,
            };
        }
        self.phase = Phase::Coast;
        self.leg += 1;
        self.leg_start = None;
        self.guard.clear();
        self.step_inner(est)
    }

    /// The library trim (position) nearest to a measured motion; turn rate weighted so
    /// that 0.1 rad/s counts like 0.3 m/s.
    pub fn nearest_trim(lib: &Library, u: f64, v: f64, r: f64) -> usize {
        let cost = |t: &automaton::library::Trim| {
            (t.u - u).powi(2) + (t.v - v).powi(2) + (3.0 * (t.r - r)).powi(2)
        };
        (0..lib.trims.len())
            .min_by(|&a, &b| cost(&lib.trims[a]).total_cmp(&cost(&lib.trims[b])))
            .expect("a library has trims")
    }

    /// Whether to decide for the next waypoint now: the active one is passed through and
    /// the policy's plan for the next, from here, flies through its radius (see
    /// [`PASS_SWITCH`]).
    fn aim_through(&self, policy: &Policy, pose: Pose, q: usize) -> bool {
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
    fn passes(&self) -> bool {
        let leg = &self.legs[self.leg];
        leg.pass_through && leg.hold_s <= 0.0 && self.leg + 1 < self.legs.len()
    }

    fn trim_setpoint(&self, q: usize, alt_m: f64) -> Setpoint {
        let t = &self.lib.trims[q];
        Setpoint {
            u_m_s: t.u_cmd,
            v_m_s: t.v_cmd,
            alt_m,
            r_rad_s: t.r_cmd,
        }
    }

    /// An output commanding trim `command` at the active leg's altitude, shown as coasting
    /// in trim `shown` (the current one), at distance `d` with `time_to_go_s`.
    fn coast_output(&self, command: usize, shown: usize, d: f64, time_to_go_s: f64) -> Output {
        Output {
            setpoint: self.trim_setpoint(command, self.legs[self.leg].alt_m),
            activity: Activity::Coast {
                trim_id: self.lib.trims[shown].id,
            },
            leg: self.leg,
            distance_m: d,
            time_to_go_s,
            reached: None,
        }
    }

    pub fn legs(&self) -> &[Leg] {
        &self.legs
    }

    /// One control step.
    pub fn step(&mut self, est: &Estimate) -> Output {
        self.reached_this_step = false;
        self.step_inner(est)
    }

    fn step_inner(&mut self, est: &Estimate) -> Output {
        let hover = self.lib.hover;
        if self.leg >= self.legs.len() {
            let last = self.legs.last().copied();
            return Output {
                setpoint: Setpoint {
                    u_m_s: 0.0,
                    v_m_s: 0.0,
                    alt_m: last.map_or(est.alt_m, |l| l.alt_m),
                    r_rad_s: 0.0,
                },
                activity: Activity::Done,
                leg: self.legs.len(),
                distance_m: 0.0,
                time_to_go_s: 0.0,
                reached: None,
            };
        }
        let Some(policy) = self.policy else {
            return match self.wpnav {
                Some(p) => self.wpnav_step(est, p),
                None => self.pursuit_step(est),
            };
        };
        let pass_table = self.pass_table().filter(|_| self.passes());
        let policy = pass_table.unwrap_or(policy);
        let leg = self.legs[self.leg];
        let q = *self
            .trim
            .get_or_insert_with(|| Self::nearest_trim(self.lib, est.u_m_s, est.v_m_s, est.r_rad_s));
        let pose = Pose::new(est.north_m, est.east_m, est.heading_rad);
        let (d, b) = pose.relative_goal(leg.north_m, leg.east_m);
        let ttg_now = policy.time_to_go(d, b, q);
        let (t0, predicted) = *self.leg_start.get_or_insert((est.t_s, ttg_now));

        // Pass-through waypoint: reached on entering the radius, whatever the trim.
        if d <= leg.radius_m
            && self.passes()
            && !matches!(self.phase, Phase::Holding { .. })
            && !self.reached_this_step
        {
            // A pass-through table's value includes the rest of the mission (its terminal
            // cost): this leg's share is the start value less the terminal at entry.
            let predicted = match pass_table {
                Some(_) => predicted - ttg_now,
                None => predicted,
            };
            return self.reach(est, d, t0, predicted);
        }
        // A running maneuver goes on until T_p.
        if let Phase::Maneuver {
            p,
            until_s,
            after_s,
        } = self.phase
        {
            if est.t_s < until_s {
                let to = self.lib.to_of(p);
                return Output {
                    setpoint: self.trim_setpoint(to, leg.alt_m),
                    activity: Activity::Maneuver {
                        maneuver_id: self.lib.maneuvers[p].id,
                        until_s,
                    },
                    leg: self.leg,
                    distance_m: d,
                    time_to_go_s: (until_s - est.t_s) + after_s,
                    reached: None,
                };
            }
            self.trim = Some(self.lib.to_of(p));
            self.phase = Phase::Coast;
            return self.step_inner(est);
        }
        if let Phase::Holding { until_s } = self.phase {
            return self.hold(est, d, until_s);
        }
        // Reached: in hover inside the radius.
        if q == hover && d <= leg.radius_m {
            if !self.reached_this_step {
                return self.reach(est, d, t0, predicted);
            }
            // Reached on the next step: hover until then.
            return self.coast_output(hover, hover, d, 0.0);
        }
        let grid = &policy.table.header.grid;
        let pose_now = [est.north_m, est.east_m, est.heading_rad];
        self.guard
            .release(pose_now, grid.dd_m, grid.bearing_step_rad());
        self.aiming_next = pass_table.is_none() && self.aim_through(policy, pose, q);
        let (dg, bg) = if self.aiming_next {
            let next = self.legs[self.leg + 1];
            pose.relative_goal(next.north_m, next.east_m)
        } else {
            (d, b)
        };
        let decision = policy.decide_avoiding(dg, bg, q, &self.guard.banned);
        let best = decision.best;
        if !best.time_to_go_s.is_finite() {
            // Nothing in the table reaches the goal from here: hover and say so upstream.
            return self.coast_output(hover, q, d, f64::INFINITY);
        }
        if best.coast_s >= self.dt_s {
            self.guard.coasted = true;
            return self.coast_output(q, q, d, best.time_to_go_s);
        }
        let p = best.maneuver;
        self.guard.started(self.lib, p, pose_now, grid.dd_m);
        let duration = self.lib.maneuvers[p].duration;
        let until_s = est.t_s + duration;
        self.phase = Phase::Maneuver {
            p,
            until_s,
            after_s: (best.time_to_go_s - duration).max(0.0),
        };
        Output {
            setpoint: self.trim_setpoint(self.lib.to_of(p), leg.alt_m),
            activity: Activity::Maneuver {
                maneuver_id: self.lib.maneuvers[p].id,
                until_s,
            },
            leg: self.leg,
            distance_m: d,
            time_to_go_s: best.time_to_go_s,
            reached: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lib() -> Library {
        Library::load(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../cost-tables/library/xcell.toml"
        ))
        .unwrap()
    }

    fn robust(lib: &Library) -> Policy {
        let grid = cost_tables::defaults::default_grid(lib, 0.5);
        let spec = automaton::PolicySpec::robust();
        let settings = automaton::SolverSettings::default();
        let t = cost_tables::defaults::load_or_solve(lib, grid, spec, settings, || {}).unwrap();
        Policy::new(t, lib, 0.05).unwrap()
    }

    fn at(t_s: f64, north_m: f64, east_m: f64) -> Estimate {
        Estimate {
            t_s,
            north_m,
            east_m,
            alt_m: 10.0,
            heading_rad: 0.0,
            u_m_s: 0.0,
            v_m_s: 0.0,
            r_rad_s: 0.0,
        }
    }

    /// Waypoints whose radii already contain the vehicle are each reported reached, one
    /// per step and in order, before the mission is done: none is lost (a 60 m acceptance
    /// radius around a small mission used to end the flight after the first).
    #[test]
    fn waypoints_reached_at_once_are_each_reported() {
        let lib = lib();
        let policy = robust(&lib);
        for pass_through in [true, false] {
            let legs: Vec<Leg> = [(5.0, 0.0), (5.0, 5.0), (0.0, 0.0)]
                .iter()
                .map(|&(north_m, east_m)| Leg {
                    north_m,
                    east_m,
                    alt_m: 10.0,
                    radius_m: 60.0,
                    hold_s: 0.0,
                    pass_through,
                })
                .collect();
            let cores = [
                Guidance::new(&policy, &lib, legs.clone(), 0.05),
                Guidance::wpnav(&lib, legs.clone(), 0.05, WpnavParams::default()),
                Guidance::pursuit(&lib, legs.clone(), 0.05),
            ];
            for mut g in cores {
                let mut reached = Vec::new();
                for k in 0..10 {
                    let out = g.step(&at(0.05 * k as f64, 0.0, 0.0));
                    reached.extend(out.reached.map(|r| r.index));
                    if out.activity == Activity::Done {
                        break;
                    }
                }
                assert_eq!(reached, vec![0, 1, 2], "pass-through {pass_through}");
            }
        }
    }

    /// Issue 13: during a maneuver the time-to-go counts down from the decision's value
    /// (the maneuver's remaining time plus the table value after it), not the start
    /// trim's value at the moving position.
    #[test]
    fn time_to_go_counts_down_through_a_maneuver() {
        let lib = lib();
        let policy = robust(&lib);
        let legs = vec![Leg {
            north_m: 20.0,
            east_m: 0.0,
            alt_m: 10.0,
            radius_m: 0.5,
            hold_s: 0.0,
            pass_through: false,
        }];
        let mut g = Guidance::new(&policy, &lib, legs, 0.05);
        let first = g.step(&at(0.0, 0.0, 0.0));
        let Activity::Maneuver { until_s, .. } = first.activity else {
            panic!("from hover 20 m short it starts a maneuver: {first:?}");
        };
        assert!(first.time_to_go_s.is_finite() && until_s > 0.2);
        let mid = g.step(&at(until_s / 2.0, 0.3, 0.0));
        assert!(matches!(mid.activity, Activity::Maneuver { .. }));
        assert!(
            (first.time_to_go_s - mid.time_to_go_s - until_s / 2.0).abs() < 1e-9,
            "{first:?} {mid:?}"
        );
        assert!(mid
            .activity
            .describe(&lib, until_s / 2.0)
            .starts_with("maneuver "));
    }

    #[test]
    fn reaches_holds_then_goes_on_and_finishes() {
        let lib = lib();
        let legs = vec![
            Leg {
                north_m: 0.0,
                east_m: 0.0,
                alt_m: 10.0,
                radius_m: 0.5,
                hold_s: 2.0,
                pass_through: false,
            },
            Leg {
                north_m: 10.0,
                east_m: 0.0,
                alt_m: 12.0,
                radius_m: 0.5,
                hold_s: 0.0,
                pass_through: false,
            },
        ];
        let mut g = Guidance::pursuit(&lib, legs, 0.05);
        let out = g.step(&at(1.0, 0.1, 0.0));
        assert_eq!(out.reached.map(|r| r.index), Some(0));
        assert_eq!(out.activity, Activity::Holding { until_s: 3.0 });
        assert_eq!(
            g.step(&at(2.0, 0.1, 0.0)).activity,
            Activity::Holding { until_s: 3.0 }
        );
        // After the hold: the next leg, 10 m north, flown at the leg's altitude.
        let out = g.step(&at(3.0, 0.1, 0.0));
        assert_eq!(out.leg, 1);
        assert!(
            out.setpoint.u_m_s > 0.5 && out.setpoint.alt_m == 12.0,
            "{out:?}"
        );
        let out = g.step(&at(20.0, 10.0, 0.1));
        assert_eq!(
            out.reached.map(|r| (r.index, r.flown_time_s)),
            Some((1, 17.0))
        );
        assert_eq!(out.activity, Activity::Done);
    }

    #[test]
    fn pass_through_waypoints_are_reached_at_speed_but_the_last_in_hover() {
        let lib = lib();
        let leg = |north_m, pass_through| Leg {
            north_m,
            east_m: 0.0,
            alt_m: 10.0,
            radius_m: 1.0,
            hold_s: 0.0,
            pass_through,
        };
        let fast = |t_s, north_m| Estimate {
            u_m_s: 2.0,
            ..at(t_s, north_m, 0.0)
        };
        for g in [
            &mut Guidance::pursuit(&lib, vec![leg(10.0, true), leg(20.0, true)], 0.05),
            &mut Guidance::new(
                &robust(&lib),
                &lib,
                vec![leg(10.0, true), leg(20.0, true)],
                0.05,
            ),
        ] {
            g.step(&fast(0.0, 0.0));
            // Inside the first radius at 2 m/s: passed, on to the second leg.
            let out = g.step(&fast(5.0, 9.5));
            assert_eq!(out.reached.map(|r| r.index), Some(0), "{out:?}");
            assert_eq!(out.leg, 1);
            // The last leg is not passed through at speed.
            let out = g.step(&fast(10.0, 19.6));
            assert_eq!(out.reached, None, "{out:?}");
        }
        // Without the flag the first waypoint is not reached at speed either.
        let mut g = Guidance::pursuit(&lib, vec![leg(10.0, false), leg(20.0, false)], 0.05);
        g.step(&fast(0.0, 0.0));
        assert_eq!(g.step(&fast(5.0, 9.5)).reached, None);
    }

    #[test]
    fn nearest_trim_is_the_measured_motion() {
        let lib = lib();
        let q = Guidance::nearest_trim(&lib, 2.9, 0.05, -1.15);
        assert_eq!(lib.trims[q].id, 20); // left turn at 3 m/s
        let q = Guidance::nearest_trim(&lib, 0.02, -0.01, 0.0);
        assert_eq!(q, lib.hover);
    }
}
