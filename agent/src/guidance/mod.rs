//! The guidance core: the paper's online policy over a list of waypoints. Pure and
//! synchronous: fed timestamped state estimates, it returns the velocity-control-system
//! command to send and what it decided. The MAVLink link is an adapter around it.
//!
//! Per control step, for the active waypoint (a "leg"):
//! - while a maneuver runs, command its end trim until T_p has passed (a maneuver is not
//!   aborted), then the current trim is to(p);
//! - a waypoint that ends in hover is reached once the vehicle hovers within the leg's
//!   radius (hold, then the next leg; see [`reach`]);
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

pub mod aim;
mod baselines;
pub mod capture;
mod hold;
pub mod lead;
mod output;
mod pass;
mod prediction;
mod reach;
pub mod rollout;
mod round_trip;
pub use crate::legs::Leg;
pub use baselines::{PURSUIT_ALIGN_RAD, PURSUIT_DECEL_M_S2, PURSUIT_RATE_RAD_S, PURSUIT_YAW_GAIN};
pub use hold::{heading_hold, HeadingGoal, HEADING_REACHED_RAD, HOLD_TURN_RATE_MAX};
pub use output::{Activity, LegResult, Output, PositionTarget, Setpoint};
pub use pass::{APPROACH_FREEZE_M, PASS_HORIZON_S, PASS_KEEP, PASS_SWITCH};
use prediction::LegStart;
use reach::stopped;
use round_trip::RoundTripGuard;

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
    /// The baseline's position target: (first leg it serves, vehicle time of its last
    /// advance, the track).
    wpnav_track: Option<(usize, f64, crate::wpnav::Track)>,
    lib: &'a Library,
    legs: Vec<Leg>,
    leg: usize,
    trim: Option<usize>,
    phase: Phase,
    dt_s: f64,
    /// The active leg's start and prediction.
    leg_start: Option<LegStart<'a>>,
    guard: RoundTripGuard,
    /// Deciding for the next waypoint while passing through the active one (see
    /// [`Guidance::aim_through`]).
    aiming_next: bool,
    /// Per leg: its pass-through table, if built (see [`Guidance::with_pass_tables`]).
    pass_tables: Vec<Option<&'a Policy>>,
    /// Per leg: pass-through tables by turn, rad, to choose from by the approach (see
    /// [`Guidance::with_pass_choices`]).
    pass_choices: Vec<Vec<(f64, &'a Policy)>>,
    /// A leg was reached in this step: the next one, even if already inside its radius,
    /// is reached on the next step, so that every step reports at most one (`Output::
    /// reached`) and none is lost.
    reached_this_step: bool,
    /// The previous step's (time, north, east): a pass-through waypoint is reached if the
    /// straight path since then passed inside its radius.
    last_pos: Option<(f64, f64, f64)>,
    /// Progress near the active waypoint, when it ends in hover ([`capture`]).
    capture: capture::CaptureWatch,
    /// Waypoints captured by the fallback so far.
    captures: usize,
    /// Per leg: the heading to turn to in hover at its waypoint (CONDITION_YAW, see
    /// [`Guidance::with_hold_headings`]).
    hold_headings: Vec<Option<HeadingGoal>>,
    /// The hold's heading target, rad, and turn rate, rad/s, once resolved at the waypoint.
    hold_heading: Option<(f64, f64)>,
    /// Aim into pass-through waypoints' circles on the approach ([`aim`]).
    aim: bool,
    /// The active leg's largest push so far, m/s.
    aim_peak_m_s: f64,
    /// Nudging into the active leg's radius ([`reach`]).
    nudging: bool,
    /// Decisions from the position led by the velocity error over this long, s ([`lead`]).
    lead_s: f64,
    /// Near-ties broken by the rest of the mission ([`rollout`]).
    rollout: bool,
    /// Stops handed to the autopilot's position controller ([`reach`]), and whether the
    /// active leg's is.
    stop_handover: bool,
    stopping: bool,
}

/// Longest open-loop plan of one leg, s of planned time: a leg's prediction, the rollout's
/// and `fly::align`'s mission plans, the first plan drawn before a flight.
pub const PLAN_LIMIT_S: f64 = 120.0;

/// Longest gap between two estimates over which the path is taken as straight, s (20 Hz
/// telemetry is 0.05 s apart; a longer gap, a dropped link, is not interpolated).
const PASS_SEGMENT_MAX_S: f64 = 0.25;

impl<'a> Guidance<'a> {
    /// `dt_s` is the control period: coasting shorter than that starts the maneuver now.
    pub fn new(policy: &'a Policy, lib: &'a Library, legs: Vec<Leg>, dt_s: f64) -> Self {
        Self::with_policy(Some(policy), lib, legs, dt_s)
    }

    /// A core at the first leg; without a policy it flies a baseline.
    fn with_policy(
        policy: Option<&'a Policy>,
        lib: &'a Library,
        legs: Vec<Leg>,
        dt_s: f64,
    ) -> Self {
        Self {
            policy,
            wpnav: None,
            wpnav_track: None,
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
            pass_choices: Vec::new(),
            reached_this_step: false,
            last_pos: None,
            capture: capture::CaptureWatch::default(),
            captures: 0,
            hold_headings: Vec::new(),
            hold_heading: None,
            aim: false,
            aim_peak_m_s: 0.0,
            nudging: false,
            lead_s: 0.0,
            rollout: false,
            stop_handover: false,
            stopping: false,
        }
    }

    /// Headings to turn to in hover at the waypoints, one per leg ([`HeadingGoal`]): a leg
    /// with one ends in hover.
    pub fn with_hold_headings(mut self, headings: Vec<Option<HeadingGoal>>) -> Self {
        self.hold_headings = headings;
        self
    }

    /// How many waypoints the capture fallback ([`capture`]) has taken so far.
    pub fn captures(&self) -> usize {
        self.captures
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
            position_target: None,
            course_step_rad: 0.0,
        }
    }

    pub fn legs(&self) -> &[Leg] {
        &self.legs
    }

    /// A core that starts at leg `k` (the legs before it flown by another core: a
    /// DO_CHANGE_SPEED hands the flight to the reduced library's core at its leg).
    pub fn starting_at_leg(mut self, k: usize) -> Self {
        self.leg = k.min(self.legs.len());
        self
    }

    /// The active leg (0-based over this core's legs).
    pub fn leg(&self) -> usize {
        self.leg
    }

    /// One control step.
    pub fn step(&mut self, est: &Estimate) -> Output {
        self.reached_this_step = false;
        let mut out = self.step_inner(est);
        self.aim_into_pass(est, &mut out);
        self.last_pos = Some((est.t_s, est.north_m, est.east_m));
        out
    }

    fn step_inner(&mut self, est: &Estimate) -> Output {
        if self.leg >= self.legs.len() {
            return self.done_output(est);
        }
        let Some(policy) = self.policy else {
            return match self.wpnav {
                Some(p) => self.wpnav_step(est, p),
                None => self.pursuit_step(est),
            };
        };
        self.choose_pass_table(est.north_m, est.east_m);
        let pass_table = self.pass_table().filter(|_| self.passes());
        let policy = pass_table.unwrap_or(policy);
        let leg = self.legs[self.leg];
        let q = *self
            .trim
            .get_or_insert_with(|| Self::nearest_trim(self.lib, est.u_m_s, est.v_m_s, est.r_rad_s));
        let pose = Pose::new(est.north_m, est.east_m, est.heading_rad);
        let (d, b) = pose.relative_goal(leg.north_m, leg.east_m);
        let start = self.leg_start(est, (policy, pass_table), pose, q, &leg);
        let t0 = start.t_s;

        // Pass-through waypoint: reached on entering the radius, whatever the trim, also
        // between two estimates.
        let d_path = self.path_distance(est, &leg, d);
        if d_path <= leg.radius_m
            && self.passes()
            && !matches!(self.phase, Phase::Holding { .. })
            && !self.reached_this_step
        {
            return self.reach(est, d_path, t0, start.prediction(Some((d, b, q))));
        }
        // No progress near a waypoint gives it to the autopilot (pass-through ones too: on
        // ArduPilot's SITL the envelope table circled one 1.7-2.2 m away for minutes).
        if !matches!(self.phase, Phase::Holding { .. }) {
            self.capture.update(est.t_s, d, leg.radius_m);
            if self.capture.fallen_back() {
                return self.capture_step(est, d, t0, start.prediction(None));
            }
        }
        // A waypoint that ends in hover: reached once the vehicle hovers inside it, a
        // maneuver running or not; else hover on inside it, or the nudge just outside.
        if let Some(out) = self.hover_end(est, (q, d), &start) {
            return out;
        }
        // A running maneuver goes on until T_p.
        if let Phase::Maneuver {
            p,
            until_s,
            after_s,
        } = self.phase
        {
            if est.t_s < until_s {
                return self.maneuver_output(p, until_s, d, (until_s - est.t_s) + after_s);
            }
            self.trim = Some(self.lib.to_of(p));
            self.phase = Phase::Coast;
            return self.step_inner(est);
        }
        if let Phase::Holding { until_s } = self.phase {
            return self.hold(est, d, until_s);
        }
        self.decide(est, policy, pass_table.is_some(), q, d)
    }

    /// The decision of the table `policy` (a pass-through table when `with_pass_table`,
    /// else the hover table, looking ahead to the next waypoint once its plan flies
    /// through this one) in trim `q` at distance `d` from the leg's waypoint: coast, or
    /// start a maneuver (the round-trip guard bans one that would undo the last).
    fn decide(
        &mut self,
        est: &Estimate,
        policy: &'a Policy,
        with_pass_table: bool,
        q: usize,
        d: f64,
    ) -> Output {
        let hover = self.lib.hover;
        let leg = self.legs[self.leg];
        let (north_m, east_m) = self.decision_position(est, q);
        let pose = Pose::new(north_m, east_m, est.heading_rad);
        let (_, b) = pose.relative_goal(leg.north_m, leg.east_m);
        let grid = &policy.table.header.grid;
        let pose_now = [est.north_m, est.east_m, est.heading_rad];
        self.guard
            .release(pose_now, grid.dd_m, grid.bearing_step_rad());
        self.aiming_next = !with_pass_table && self.aim_through(policy, pose, q);
        let (dg, bg) = if self.aiming_next {
            let next = self.legs[self.leg + 1];
            pose.relative_goal(next.north_m, next.east_m)
        } else {
            (d, b)
        };
        let decision = policy.decide_avoiding(dg, bg, q, &self.guard.banned);
        // The rollout plans a leg with the table that flies it: not the hover table's
        // look-ahead through a pass-through waypoint.
        let best = if self.aiming_next || (!with_pass_table && self.passes()) {
            decision.best
        } else {
            self.rollout_choice(policy, with_pass_table, pose, q, &decision)
        };
        if !best.time_to_go_s.is_finite() {
            // Nothing in the table reaches the goal from here: hover and say so upstream.
            return self.coast_output(hover, q, d, f64::INFINITY);
        }
        if best.coast_s >= self.dt_s {
            self.guard.coasted = true;
            return self.coast_output(q, q, d, best.time_to_go_s);
        }
        let p = best.maneuver;
        if self.hands_over_stop(est, p, d) {
            self.stopping = true;
            return self.stop_output(est, d);
        }
        self.guard.started(self.lib, p, pose_now, grid.dd_m);
        let duration = self.lib.maneuvers[p].duration;
        let until_s = est.t_s + duration;
        self.phase = Phase::Maneuver {
            p,
            until_s,
            after_s: (best.time_to_go_s - duration).max(0.0),
        };
        Output {
            course_step_rad: self.lib.maneuvers[p].course_step_deg.to_radians(),
            ..self.maneuver_output(p, until_s, d, best.time_to_go_s)
        }
    }

    /// After the last leg: hover at its altitude.
    fn done_output(&self, est: &Estimate) -> Output {
        let last = self.legs.last().copied();
        Output {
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
            position_target: None,
            course_step_rad: 0.0,
        }
    }

    /// The distance from the leg's waypoint to the path flown since the previous estimate
    /// (`d` when there is none, or the gap is longer than [`PASS_SEGMENT_MAX_S`]): the
    /// vehicle moves continuously between two estimates; ArduPilot tests its radius at its
    /// 400 Hz loop, we at the telemetry rate, 0.5 m apart at 10 m/s.
    fn path_distance(&self, est: &Estimate, leg: &Leg, d: f64) -> f64 {
        match self.last_pos {
            Some((t, n, e)) if est.t_s - t <= PASS_SEGMENT_MAX_S => {
                let (wp, from) = ((leg.north_m, leg.east_m), (n, e));
                automaton::plan::segment_distance(wp, from, (est.north_m, est.east_m))
            }
            _ => d,
        }
    }

    /// Maneuver `p` running until `until_s`: its end trim's commands at the leg's altitude.
    fn maneuver_output(&self, p: usize, until_s: f64, d: f64, time_to_go_s: f64) -> Output {
        Output {
            setpoint: self.trim_setpoint(self.lib.to_of(p), self.legs[self.leg].alt_m),
            activity: Activity::Maneuver {
                maneuver_id: self.lib.maneuvers[p].id,
                until_s,
            },
            leg: self.leg,
            distance_m: d,
            time_to_go_s,
            reached: None,
            position_target: None,
            course_step_rad: 0.0,
        }
    }
}

#[cfg(test)]
mod aim_tests;
#[cfg(test)]
mod course_step_tests;
#[cfg(test)]
mod reach_tests;
#[cfg(test)]
mod tests;
