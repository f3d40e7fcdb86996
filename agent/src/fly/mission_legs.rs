//! The mission as legs: metres from home in the order flown (`missions::sequence`:
//! DO_JUMPs unrolled), with each leg's mission item, lap, DO commands, hold heading and
//! speed limit.

use super::actions::Pending;
use super::FlyOptions;
use crate::guidance::{HeadingGoal, Leg};
use anyhow::{bail, Result};
use missions::{Command, Mission, Position};

/// A mission as legs in metres from home, in the order flown (`missions::sequence`:
/// DO_JUMPs unrolled): the take-off altitude (if it has a take-off), whether it ends
/// landing, and per leg its mission item, lap, DO commands and hold heading.
#[derive(Default)]
pub(super) struct MissionLegs {
    pub(super) legs: Vec<Leg>,
    pub(super) takeoff_alt: Option<f64>,
    pub(super) land_at_end: bool,
    /// Per leg: the mission number of its navigation item (for MISSION_CURRENT).
    pub(super) seqs: Vec<u32>,
    /// Per leg: the DO commands and conditions run while it is flown, and its lap.
    pub(super) actions: Vec<(Vec<Pending>, u32)>,
    /// The DO command started when the last leg is reached.
    pub(super) after: Option<Pending>,
    /// Per leg: the heading to turn to in hover at its waypoint (CONDITION_YAW).
    pub(super) headings: Vec<Option<HeadingGoal>>,
    /// Some(n): a DO_JUMP repeats for ever and the flight stops at lap n (--max-laps).
    pub(super) capped_at_lap: Option<u32>,
    /// Items left out with --skip-unsupported, for a warning each.
    pub(super) left_out: Vec<String>,
    /// Per leg: the speed limit a DO_CHANGE_SPEED put in force on it, m/s (None: the
    /// library's own speeds).
    pub(super) speed_caps: Vec<Option<f64>>,
    /// Each speed limit a DO_CHANGE_SPEED sets, with the file and line of the first.
    pub(super) cap_lines: Vec<(f64, String)>,
    /// The speed limit in force for the next leg pushed.
    cap: Option<f64>,
}

impl MissionLegs {
    fn push(&mut self, leg: Leg, seq: u32, lap: u32, during: Vec<Pending>) {
        self.legs.push(leg);
        self.seqs.push(seq);
        self.actions.push((during, lap));
        self.headings.push(None);
        self.speed_caps.push(self.cap);
    }

    /// The DO commands and conditions run on a step's leg that shape the flight: a
    /// DO_CHANGE_SPEED puts its limit in force from this leg (AP_Mission runs it at the
    /// start of the leg to the next waypoint) until the next one; a DO_SET_HOME moves
    /// `rtl_to`; a CONDITION_YAW is returned, the heading to hold at the leg's waypoint.
    fn conditions(
        &mut self,
        mission: &Mission,
        during: &[usize],
        home: (f64, f64, f64),
        rtl_to: &mut (f64, f64),
    ) -> Option<HeadingGoal> {
        let file = mission.file.display();
        let mut heading = None;
        for &k in during {
            let d = &mission.items[k];
            match d.command {
                Command::ChangeSpeed { speed_m_s: Some(v) } => {
                    self.cap = v.is_finite().then_some(v);
                    if v.is_finite() && !self.cap_lines.iter().any(|(c, _)| *c == v) {
                        self.cap_lines.push((v, format!("{file}: {}", d.origin)));
                    }
                }
                Command::ConditionYaw {
                    angle_deg,
                    rate_deg_s,
                    direction,
                    relative,
                } => {
                    let sign = if relative && direction < 0 { -1.0 } else { 1.0 };
                    heading = Some(HeadingGoal {
                        angle_rad: sign * angle_deg.to_radians(),
                        relative,
                        rate_rad_s: (rate_deg_s > 0.0).then(|| rate_deg_s.to_radians()),
                    });
                }
                Command::SetHome { .. } => {
                    *rtl_to = match missions::command::set_home_point(d, mission.home) {
                        Some(p) => {
                            automaton::frame::ned_from_geo((home.0, home.1), p.lat_deg, p.lon_deg)
                        }
                        // "Here": where the vehicle is when it runs, on the way to this leg.
                        None => self
                            .legs
                            .last()
                            .map_or((0.0, 0.0), |l: &Leg| (l.north_m, l.east_m)),
                    };
                }
                _ => {}
            }
        }
        heading
    }

    /// Pushes the legs of navigation item `nav` (its DO commands `during` on the first),
    /// flown from `at`; says whether the item ends the flight, or is the take-off from the
    /// ground (no leg: its DO commands go to the next). Long: one arm per navigation
    /// command of ArduCopter's AUTO set, each a few lines, read best side by side.
    fn push_nav(
        &mut self,
        mission: &Mission,
        nav: usize,
        lap: u32,
        mut during: Vec<Pending>,
        at: Place,
        opts: &FlyOptions,
    ) -> Result<Nav> {
        let file = mission.file.display();
        let it = &mission.items[nav];
        let Place {
            ne,
            alt,
            here,
            prev_alt,
            rtl_to,
        } = at;
        let leg = |(n, e): (f64, f64), alt_m: f64, hold_s: f64, pass_through: bool| Leg {
            north_m: n,
            east_m: e,
            alt_m,
            radius_m: opts.radius_m,
            hold_s,
            pass_through,
        };
        let position = || ne.ok_or_else(|| anyhow::anyhow!("{file}: {}: no position", it.origin));
        match it.command {
            Command::Takeoff if self.legs.is_empty() => {
                self.takeoff_alt = Some(alt);
                return Ok(Nav::TakeoffFirst(during));
            }
            // A take-off in the air climbs where the vehicle is.
            Command::Takeoff => self.push(leg(here, alt, 0.0, false), it.seq, lap, during),
            Command::Waypoint { hold_s, radius_m } => {
                let mut l = leg(position()?, alt, hold_s, !opts.stop_at_waypoints);
                l.radius_m = radius_m.unwrap_or(opts.radius_m).max(opts.radius_m);
                self.push(l, it.seq, lap, during);
            }
            Command::LoiterTime { time_s } => {
                self.push(leg(position()?, alt, time_s, false), it.seq, lap, during)
            }
            Command::LoiterToAlt => {
                self.push(leg(position()?, alt, 0.0, false), it.seq, lap, during)
            }
            // Until the mission is interrupted (Ctrl-C, --timeout) or the pilot takes over.
            Command::LoiterUnlimited => self.push(
                leg(position()?, alt, f64::INFINITY, false),
                it.seq,
                lap,
                during,
            ),
            Command::LoiterTurns {
                turns,
                radius_m,
                ccw,
            } => {
                let c = position()?;
                for (k, p) in loiter_points(c, here, radius_m, turns, ccw)
                    .into_iter()
                    .enumerate()
                {
                    let d = if k == 0 {
                        std::mem::take(&mut during)
                    } else {
                        Vec::new()
                    };
                    self.push(leg(p, alt, 0.0, !opts.stop_at_waypoints), it.seq, lap, d);
                }
            }
            // NAV_DELAY: hover where the vehicle is.
            Command::Delay { time_s } => {
                self.push(leg(here, prev_alt, time_s, false), it.seq, lap, during)
            }
            // NAV_LAND at lat/lon 0 lands where the vehicle is: no leg of its own, unless
            // DO commands run on it (or nothing was flown before it).
            Command::Land => {
                if ne.is_some() || !during.is_empty() || self.legs.is_empty() {
                    let p = ne.unwrap_or(here);
                    self.push(leg(p, prev_alt, 0.0, false), it.seq, lap, during);
                }
                self.land_at_end = true;
                return Ok(Nav::Ends);
            }
            Command::ReturnToLaunch => {
                self.push(leg(rtl_to, prev_alt, 0.0, false), it.seq, lap, during);
                self.land_at_end = true;
                return Ok(Nav::Ends);
            }
            other => bail!(
                "{file}: {}: {other:?} is not a navigation command",
                it.origin
            ),
        }
        Ok(Nav::Legs)
    }

    /// The distinct speed limits the legs fly under (DO_CHANGE_SPEED), each with the
    /// line that first sets it.
    fn distinct_caps(&self) -> Vec<(f64, String)> {
        self.cap_lines
            .iter()
            .filter(|(v, _)| self.speed_caps.contains(&Some(*v)))
            .cloned()
            .collect()
    }

    /// The DO_CHANGE_SPEED limits that slow `lib` (below its top speed): per leg, the one in
    /// force, m/s, and the distinct ones with the line that first sets each.
    pub(super) fn speed_limits(&self, lib: &automaton::Library) -> SpeedLimits {
        let top = lib.max_speed_m_s();
        let per_leg = self
            .speed_caps
            .iter()
            .map(|c| c.filter(|&v| v < top - 1e-9))
            .collect();
        let distinct = self
            .distinct_caps()
            .into_iter()
            .filter(|(v, _)| *v < top - 1e-9)
            .collect();
        SpeedLimits { per_leg, distinct }
    }
}

/// A mission's speed limits for one library ([`MissionLegs::speed_limits`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub(super) struct SpeedLimits {
    /// Per leg, the limit in force, m/s (None: the library's own speeds).
    pub per_leg: Vec<Option<f64>>,
    /// The distinct limits, each with the line that first sets it.
    pub distinct: Vec<(f64, String)>,
}

/// Where a navigation item is flown from: its own position (None: "here") and altitude
/// from home, where the vehicle is (the last leg's waypoint), that leg's altitude, and
/// where RTL returns to.
#[derive(Clone, Copy)]
struct Place {
    ne: Option<(f64, f64)>,
    alt: f64,
    here: (f64, f64),
    prev_alt: f64,
    rtl_to: (f64, f64),
}

/// What a navigation item does to the flight besides its legs.
enum Nav {
    Legs,
    /// The take-off from the ground: no leg; its DO commands run on the next.
    TakeoffFirst(Vec<Pending>),
    /// A landing or RTL: the flight ends.
    Ends,
}

/// Points flown around a NAV_LOITER_TURNS circle per turn (pass-through waypoints 45
/// degrees apart).
pub const LOITER_POINTS_PER_TURN: usize = 8;

/// A position in metres from home (north, east, altitude up); None for "here".
fn ned_of(p: Position, home: (f64, f64, f64)) -> (Option<(f64, f64)>, f64) {
    match p {
        Position::Global {
            lat_deg,
            lon_deg,
            alt_m,
            amsl,
        } => (
            Some(automaton::frame::ned_from_geo(
                (home.0, home.1),
                lat_deg,
                lon_deg,
            )),
            if amsl { alt_m - home.2 } else { alt_m },
        ),
        Position::Local {
            north_m,
            east_m,
            alt_m,
        } => (Some((north_m, east_m)), alt_m),
        Position::None { alt_m } => (None, alt_m),
    }
}

pub(super) fn legs_of(
    mission: &Mission,
    home: (f64, f64, f64),
    opts: &FlyOptions,
) -> Result<MissionLegs> {
    let file = mission.file.display();
    let seq = missions::sequence(mission, opts.max_laps)?;
    let mut out = MissionLegs {
        capped_at_lap: seq.capped_at_lap,
        ..MissionLegs::default()
    };
    let pending = |k: usize| Pending::of(&mission.items[k]);
    // Where RTL returns to (DO_SET_HOME moves it), and DO commands of steps without a leg
    // of their own (a take-off's), carried to the next leg.
    let mut rtl_to = (0.0, 0.0);
    let mut carried: Vec<Pending> = Vec::new();
    let mut ended = false;
    let mut ended_at_last = false;
    for (si, step) in seq.steps.iter().enumerate() {
        let it = &mission.items[step.nav];
        let (ne, alt) = ned_of(it.position, home);
        if let Some(d) = ne
            .map(|(n, e)| n.hypot(e))
            .filter(|&d| d > opts.max_range_m)
        {
            let max = opts.max_range_m;
            bail!(
                "{file}: {}: the waypoint is {d:.0} m from home, beyond --max-range {max:.0} m",
                it.origin
            );
        }
        let mut during = std::mem::take(&mut carried);
        let heading = out.conditions(mission, &step.during, home, &mut rtl_to);
        during.extend(step.during.iter().map(|&k| pending(k)));
        let last = out.legs.last().copied();
        let at = Place {
            ne,
            alt,
            here: last.map_or(rtl_to, |l| (l.north_m, l.east_m)),
            prev_alt: last.map_or(opts_default_alt(out.takeoff_alt), |l| l.alt_m),
            rtl_to,
        };
        let before = out.legs.len();
        match out.push_nav(mission, step.nav, step.lap, during, at, opts)? {
            Nav::Legs => {}
            Nav::TakeoffFirst(d) => {
                carried = d;
                continue;
            }
            Nav::Ends => ended = true,
        }
        // A leg whose hold is where the vehicle is (NAV_DELAY) ends the one before in
        // hover; a CONDITION_YAW turns the nose in hover at the step's last leg.
        if matches!(it.command, Command::Delay { .. }) && before > 0 {
            out.legs[before - 1].pass_through = false;
        }
        if let (Some(h), Some(slot)) = (heading, out.headings.last_mut()) {
            *slot = Some(h);
            out.legs.last_mut().expect("a leg").pass_through = false;
        }
        if ended {
            ended_at_last = si + 1 == seq.steps.len();
            break;
        }
    }
    if out.legs.is_empty() {
        bail!("{file}: no waypoint to fly");
    }
    // The DO command after the last navigation item, unless a landing ended the flight
    // before it.
    if !ended || ended_at_last {
        out.after = seq.after.map(pending);
    }
    Ok(out)
}

/// The altitude of a leg with no position before any other: the take-off's, else 10 m.
fn opts_default_alt(takeoff_alt: Option<f64>) -> f64 {
    takeoff_alt.unwrap_or(10.0)
}

/// Pass-through points around a circle of `radius_m` about `center` for `turns` turns,
/// starting at the edge nearest `from` (ArduCopter flies to the circle's edge first),
/// clockwise seen from above unless `ccw`; at least one point.
pub fn loiter_points(
    center: (f64, f64),
    from: (f64, f64),
    radius_m: f64,
    turns: f64,
    ccw: bool,
) -> Vec<(f64, f64)> {
    let start = (from.1 - center.1).atan2(from.0 - center.0);
    let start = if start.is_finite() { start } else { 0.0 };
    let steps = (turns * LOITER_POINTS_PER_TURN as f64).round().max(0.0) as usize;
    let dir = if ccw { -1.0 } else { 1.0 };
    (0..=steps)
        .map(|k| {
            let a = start + dir * k as f64 * std::f64::consts::TAU / LOITER_POINTS_PER_TURN as f64;
            (center.0 + radius_m * a.cos(), center.1 + radius_m * a.sin())
        })
        .collect()
}

/// Where a file mission's legs are measured from before the vehicle's home is known: the
/// mission's home, else its first global position.
pub(super) fn file_home(m: &Mission) -> (f64, f64, f64) {
    m.home
        .map(|h| (h.lat_deg, h.lon_deg, h.alt_amsl_m))
        .or_else(|| {
            m.items.iter().find_map(|it| match it.position {
                Position::Global {
                    lat_deg, lon_deg, ..
                } => Some((lat_deg, lon_deg, 0.0)),
                _ => None,
            })
        })
        .unwrap_or((0.0, 0.0, 0.0))
}
