//! The flight's supervisor: the safety rules and the bookkeeping of `ma-agent fly` as a
//! synchronous state machine fed by events, like the simulator's vehicle. The async loop
//! in `fly` only turns the link into [`Event`]s and carries out the [`Action`]s; every
//! rule (link loss, stale state, leaving GUIDED, the flight time limit, interrupts) is
//! here and unit-tested without a socket.
//!
//! Rules, in the order they are applied to each event:
//! - an interrupt (SIGINT/SIGTERM) commands a hover and ends the flight;
//! - no HEARTBEAT for [`HEARTBEAT_LOST`]: the link is lost, set-points stop (ArduPilot's
//!   GUIDED times a velocity target out by itself) until it comes back; after
//!   [`GIVE_UP_LINK`] the flight ends;
//! - no state for [`STALE_STATE`]: hover until state comes back;
//! - out of GUIDED (the pilot or a failsafe took over): paused, no set-points, until the
//!   vehicle is back in GUIDED;
//! - otherwise the guidance core steps on the estimate: each reached waypoint is reported,
//!   the set-point is sent, and once a second the progress (line and NAMED_VALUE_FLOATs);
//! - after `timeout_s` of flight, or when the last waypoint is reached: hover, end.

use crate::guidance::{Activity, Estimate, Guidance, LegResult};

mod link_rules;
use automaton::Library;
pub use link_rules::{LinkRules, Verdict};
use std::time::Duration;

/// No state for this long (wall time): command a hover.
pub const STALE_STATE: Duration = Duration::from_secs(1);
/// No HEARTBEAT for this long: the link is lost; stop streaming and wait.
pub const HEARTBEAT_LOST: Duration = Duration::from_secs(3);
/// Give the flight up after the link has been lost this long.
pub const GIVE_UP_LINK: Duration = Duration::from_secs(60);

/// What the flight loop tells the supervisor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Event {
    /// A new state sample arrived. `estimate` is None until the vehicle's state is
    /// complete; `mode` is the HEARTBEAT's custom mode (ArduCopter numbering);
    /// `heartbeat_age` is the time since the last HEARTBEAT.
    State {
        estimate: Option<Estimate>,
        mode: Option<u32>,
        heartbeat_age: Duration,
    },
    /// No state sample for [`STALE_STATE`].
    Stale { heartbeat_age: Duration },
    /// SIGINT or SIGTERM.
    Interrupt,
}

/// What the supervisor asks the flight loop to do, in order.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Body-frame velocity set-point (forward, right, down m/s; yaw rate rad/s).
    Velocity {
        u_m_s: f64,
        v_m_s: f64,
        vz_m_s: f64,
        r_rad_s: f64,
    },
    /// The command frame's course steps by this angle, rad, clockwise, before the
    /// velocity that follows (a maneuver with a course step starts).
    CourseStep(f64),
    /// GUIDED position set-point (local NED from home, altitude up, heading held): the
    /// capture fallback hands the waypoint to the autopilot's position controller.
    Position(crate::guidance::PositionTarget),
    /// A line for the operator (stderr).
    Say(String),
    /// A waypoint was reached (`index` counts the whole mission's legs).
    Reached(LegResult),
    /// A row of the flight record.
    Record {
        estimate: Estimate,
        output: crate::guidance::Output,
    },
    /// Once a second: flush the record and send the progress as NAMED_VALUE_FLOATs
    /// (MA_TTG, MA_DIST, MA_WP) stamped `time_boot_ms`.
    Progress {
        time_to_go_s: f64,
        distance_m: f64,
        waypoint: usize,
        time_boot_ms: u32,
    },
    /// The flight is over; the summary's message (empty: decided by the waypoints).
    Finish(String),
}

/// The hover set-point.
pub const HOVER: Action = Action::Velocity {
    u_m_s: 0.0,
    v_m_s: 0.0,
    vz_m_s: 0.0,
    r_rad_s: 0.0,
};

/// Climb-rate gain on the altitude error, 1/s, and its limit, m/s.
const ALT_GAIN_1_S: f64 = 1.0;
const MAX_CLIMB_M_S: f64 = 1.5;

/// The supervisor of one flight.
pub struct Supervisor<'a> {
    guidance: Guidance<'a>,
    lib: &'a Library,
    /// Legs an earlier run reached (not flown again) and the mission's legs.
    skip: usize,
    n_legs: usize,
    timeout_s: f64,
    t_start: Option<f64>,
    last_print: f64,
    rules: LinkRules,
    /// The previous step was under the capture fallback.
    capturing: bool,
    finished: bool,
    /// Per leg of the mission: its lap (DO_JUMP), shown when there is more than one.
    laps: Vec<u32>,
    /// Waypoints reached in this flight.
    pub results: Vec<LegResult>,
    /// Waypoints a ground station's jump went past, not reached (over the mission).
    pub skipped: Vec<usize>,
}

impl<'a> Supervisor<'a> {
    /// `guidance` flies the legs from `skip` on of a mission of `n_legs`.
    pub fn new(
        guidance: Guidance<'a>,
        lib: &'a Library,
        skip: usize,
        n_legs: usize,
        timeout_s: f64,
    ) -> Self {
        Supervisor {
            guidance,
            lib,
            skip,
            n_legs,
            timeout_s,
            t_start: None,
            last_print: f64::NEG_INFINITY,
            rules: LinkRules::default(),
            capturing: false,
            finished: false,
            laps: Vec::new(),
            results: Vec::new(),
            skipped: Vec::new(),
        }
    }

    /// The lap of every leg of the mission (DO_JUMP repeats), for the progress lines.
    pub fn with_laps(mut self, laps: Vec<u32>) -> Self {
        self.laps = laps;
        self
    }

    /// "waypoint 5/12", with " (lap 2)" on a mission that repeats (`index` counts the
    /// mission's legs from 0).
    fn waypoint(&self, index: usize) -> String {
        match self.laps.get(index) {
            Some(lap) if self.laps.iter().any(|&l| l > 1) => {
                format!("waypoint {}/{} (lap {lap})", index + 1, self.n_legs)
            }
            _ => format!("waypoint {}/{}", index + 1, self.n_legs),
        }
    }

    /// The flight's first vehicle time, s (the time base of the progress lines).
    /// The guidance core, e.g. to hand it pass-through tables built during the flight.
    pub fn guidance_mut(&mut self) -> &mut Guidance<'a> {
        &mut self.guidance
    }

    /// Another core from here on, with its library (DO_CHANGE_SPEED: the reduced
    /// library's core at the same leg); the flight's bookkeeping carries on.
    pub fn replace_guidance(&mut self, guidance: Guidance<'a>, lib: &'a Library) {
        self.guidance = guidance;
        self.lib = lib;
    }

    pub fn start_at(&mut self, t_s: f64) {
        self.t_start = Some(t_s);
    }

    pub fn finished(&self) -> bool {
        self.finished
    }

    /// Whether every leg of the mission is reached (in this flight or an earlier one), or
    /// was jumped over by the ground station.
    pub fn all_reached(&self) -> bool {
        (self.skip..self.n_legs)
            .all(|i| self.skipped.contains(&i) || self.results.iter().any(|r| r.index == i))
    }

    /// A ground station's jump to leg `to` of the mission (at least `skip`,
    /// `current::jump_target`): the legs passed over forward are skipped unless reached;
    /// the legs gone back over are flown again.
    pub fn jump(&mut self, to: usize) {
        let from = self.skip + self.guidance.leg();
        let reached = |i: usize| self.results.iter().any(|r| r.index == i);
        let passed: Vec<usize> = (from..to).filter(|&i| !reached(i)).collect();
        self.skipped
            .retain(|&i| i < to.min(from) || i >= from.max(to));
        self.skipped.extend(passed);
        self.capturing = false;
        self.guidance.jump_to_leg(to - self.skip);
    }

    fn finish(&mut self, out: &mut Vec<Action>, hover: bool, message: String) {
        if hover {
            out.push(HOVER);
        }
        out.push(Action::Finish(message));
        self.finished = true;
    }

    /// A step's outputs: the capture said when it begins, the set-point (the autopilot's
    /// position target under the capture or a stop handed over, else velocity with the
    /// climb rate to the leg's altitude), and once a second the progress.
    fn step_actions(
        &mut self,
        est: &Estimate,
        o: &crate::guidance::Output,
        t_start: f64,
        out: &mut Vec<Action>,
    ) {
        let capturing = o.activity == crate::guidance::Activity::Capture;
        if capturing && !self.capturing {
            use crate::guidance::capture::{
                CAPTURE_DWELL_BAND_M, CAPTURE_DWELL_S, CAPTURE_NEAR_M, CAPTURE_NO_PROGRESS_S,
            };
            out.push(Action::Say(format!(
                "no progress within {CAPTURE_NEAR_M:.0} m of {} for {CAPTURE_NO_PROGRESS_S:.0} s, \
                 or {CAPTURE_DWELL_S:.0} s within {CAPTURE_DWELL_BAND_M:.0} m outside its radius: \
                 the autopilot's position controller captures it",
                self.waypoint(o.leg + self.skip),
            )));
        }
        self.capturing = capturing;
        match o.position_target {
            Some(target) => out.push(Action::Position(target)),
            None => {
                let sp = o.setpoint;
                if o.course_step_rad != 0.0 {
                    out.push(Action::CourseStep(o.course_step_rad));
                }
                out.push(Action::Velocity {
                    u_m_s: sp.u_m_s,
                    v_m_s: sp.v_m_s,
                    vz_m_s: -(ALT_GAIN_1_S * (sp.alt_m - est.alt_m))
                        .clamp(-MAX_CLIMB_M_S, MAX_CLIMB_M_S),
                    r_rad_s: sp.r_rad_s,
                });
            }
        }
        if est.t_s - self.last_print >= 1.0 {
            self.last_print = est.t_s;
            out.push(Action::Progress {
                time_to_go_s: if o.time_to_go_s.is_finite() {
                    o.time_to_go_s
                } else {
                    -1.0
                },
                distance_m: o.distance_m,
                waypoint: o.leg + 1,
                time_boot_ms: (est.t_s * 1000.0) as u32,
            });
            out.push(Action::Say(format!(
                "t {:6.1} s  {}  distance {:6.2} m  time-to-go {:6.2} s  {}",
                est.t_s - t_start,
                self.waypoint(o.leg + self.skip),
                o.distance_m,
                o.time_to_go_s,
                o.activity.describe(self.lib, est.t_s)
            )));
        }
    }

    /// The actions for one event (see the module doc for the rules).
    pub fn on(&mut self, event: Event) -> Vec<Action> {
        let mut out = Vec::new();
        if self.finished {
            return out;
        }
        let estimate = match self.rules.assess(event, &mut out) {
            Verdict::Interrupted => {
                self.finish(&mut out, true, "interrupted: commanded hover".into());
                return out;
            }
            Verdict::GiveUp => {
                let m = format!("link lost for {:.0} s", GIVE_UP_LINK.as_secs_f64());
                self.finish(&mut out, false, m);
                return out;
            }
            Verdict::Hover => {
                out.push(HOVER);
                return out;
            }
            Verdict::Wait | Verdict::NotGuided(_) => return out,
            Verdict::Fly(estimate) => estimate,
        };
        let Some(est) = estimate else { return out };
        let t_start = *self.t_start.get_or_insert(est.t_s);
        let o = self.guidance.step(&est);
        if let Some(mut r) = o.reached {
            r.index += self.skip;
            // Journal first, line second: a kill right after the line (a user reading
            // "reached") leaves the journal saying so.
            out.push(Action::Reached(r));
            out.push(Action::Say(format!(
                "{} reached in {:.2} s (table predicted {:.2} s), error {:.2} m{}",
                self.waypoint(r.index),
                r.flown_time_s,
                r.predicted_time_s,
                r.error_m,
                if r.captured {
                    " (captured by the autopilot)"
                } else {
                    ""
                }
            )));
            self.results.push(r);
        }
        if o.activity == Activity::Done {
            self.finish(&mut out, true, String::new());
            return out;
        }
        out.push(Action::Record {
            estimate: est,
            output: o,
        });
        self.step_actions(&est, &o, t_start, &mut out);
        if est.t_s - t_start > self.timeout_s {
            let m = format!("gave up after {:.0} s of flight", self.timeout_s);
            self.finish(&mut out, true, m);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guidance::Leg;
    use crate::link::MODE_GUIDED;

    fn lib() -> Library {
        cost_tables::defaults::load_library(None, cost_tables::defaults::Builtin::Paper).unwrap()
    }

    fn legs() -> Vec<Leg> {
        vec![Leg {
            north_m: 20.0,
            east_m: 0.0,
            alt_m: 10.0,
            radius_m: 1.0,
            hold_s: 0.0,
            pass_through: false,
        }]
    }

    fn state(t_s: f64, north_m: f64, guided: bool, heartbeat_s: f64) -> Event {
        Event::State {
            estimate: Some(Estimate {
                t_s,
                north_m,
                east_m: 0.0,
                alt_m: 10.0,
                heading_rad: 0.0,
                u_m_s: 0.0,
                v_m_s: 0.0,
                r_rad_s: 0.0,
            }),
            mode: Some(if guided { MODE_GUIDED } else { 5 }),
            heartbeat_age: Duration::from_secs_f64(heartbeat_s),
        }
    }

    fn velocities(a: &[Action]) -> usize {
        a.iter()
            .filter(|a| matches!(a, Action::Velocity { .. }))
            .count()
    }

    fn finish(a: &[Action]) -> Option<&str> {
        a.iter().find_map(|a| match a {
            Action::Finish(m) => Some(m.as_str()),
            _ => None,
        })
    }

    #[test]
    fn streams_set_points_while_the_link_is_up_and_guided() {
        let lib = lib();
        let mut s = Supervisor::new(Guidance::pursuit(&lib, legs(), 0.05), &lib, 0, 1, 300.0);
        let a = s.on(state(10.0, 0.0, true, 0.5));
        assert_eq!(velocities(&a), 1);
        assert!(a
            .iter()
            .any(|a| matches!(a, Action::Progress { waypoint: 1, .. })));
        // The progress comes once a second, the set-point every step.
        let a = s.on(state(10.05, 0.0, true, 0.5));
        assert_eq!(velocities(&a), 1);
        assert!(!a.iter().any(|a| matches!(a, Action::Progress { .. })));
    }

    #[test]
    fn a_lost_heartbeat_stops_the_set_points_and_ends_the_flight_after_a_minute() {
        let lib = lib();
        let mut s = Supervisor::new(Guidance::pursuit(&lib, legs(), 0.05), &lib, 0, 1, 300.0);
        s.on(state(10.0, 0.0, true, 0.5));
        let a = s.on(state(10.05, 0.0, true, 3.5));
        assert_eq!(velocities(&a), 0, "{a:?}");
        assert!(!s.finished());
        let a = s.on(Event::Stale {
            heartbeat_age: Duration::from_secs(30),
        });
        assert_eq!((velocities(&a), s.finished()), (0, false), "{a:?}");
        let a = s.on(state(40.0, 0.0, true, 0.2));
        assert_eq!(velocities(&a), 1, "resumes: {a:?}");
        s.on(state(40.05, 0.0, true, 3.5));
        let a = s.on(state(40.1, 0.0, true, 61.0));
        assert_eq!(finish(&a), Some("link lost for 60 s"));
        assert_eq!(velocities(&a), 0, "no set-point on a dead link");
        assert!(s.finished() && s.on(state(41.0, 0.0, true, 0.1)).is_empty());
    }

    #[test]
    fn stale_state_hovers_and_leaving_guided_pauses() {
        let lib = lib();
        let mut s = Supervisor::new(Guidance::pursuit(&lib, legs(), 0.05), &lib, 0, 1, 300.0);
        let a = s.on(Event::Stale {
            heartbeat_age: Duration::from_millis(500),
        });
        assert!(a.contains(&HOVER) && !s.finished(), "{a:?}");
        let a = s.on(state(10.0, 0.0, false, 0.5));
        assert_eq!(velocities(&a), 0, "paused out of GUIDED: {a:?}");
        let a = s.on(state(10.05, 0.0, false, 0.5));
        assert!(a.is_empty(), "said once: {a:?}");
        let a = s.on(state(10.1, 0.0, true, 0.5));
        assert_eq!(velocities(&a), 1, "{a:?}");
    }

    #[test]
    fn an_interrupt_or_the_time_limit_hovers_and_ends() {
        let lib = lib();
        let mut s = Supervisor::new(Guidance::pursuit(&lib, legs(), 0.05), &lib, 0, 1, 300.0);
        s.on(state(10.0, 0.0, true, 0.5));
        let a = s.on(Event::Interrupt);
        assert_eq!(
            a,
            vec![HOVER, Action::Finish("interrupted: commanded hover".into())]
        );
        let mut s = Supervisor::new(Guidance::pursuit(&lib, legs(), 0.05), &lib, 0, 1, 5.0);
        s.on(state(10.0, 0.0, true, 0.5));
        let a = s.on(state(15.1, 0.0, true, 0.5));
        assert_eq!(finish(&a), Some("gave up after 5 s of flight"));
        assert_eq!(a[a.len() - 2], HOVER);
    }

    #[test]
    fn a_reached_waypoint_counts_the_legs_an_earlier_run_reached() {
        let lib = lib();
        // Leg 2 of 2 (leg 1 reached by an earlier run), the vehicle already inside it:
        // pursuit reaches it in hover.
        let mut s = Supervisor::new(Guidance::pursuit(&lib, legs(), 0.05), &lib, 1, 2, 300.0);
        let mut reached = None;
        for k in 0..40 {
            let actions = s.on(state(10.0 + 0.05 * k as f64, 20.0, true, 0.5));
            for (i, a) in actions.iter().enumerate() {
                if let Action::Reached(r) = a {
                    reached = Some(r.index);
                    // The journal is written before the line a user (or a script) reads.
                    let said = actions
                        .iter()
                        .position(|a| matches!(a, Action::Say(l) if l.contains("reached")));
                    assert!(said.is_some_and(|p| p > i), "{actions:?}");
                }
            }
            if s.finished() {
                break;
            }
        }
        assert_eq!(reached, Some(1));
        assert!(s.finished() && s.all_reached());
    }
}
