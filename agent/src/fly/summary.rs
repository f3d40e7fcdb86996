//! What `fly` is asked (`FlyOptions`) and what it answers (`FlightSummary`, the JSON of
//! `--json`), and the estimate decoded from the link's state.

use super::actions;
use crate::guidance::Estimate;
use crate::link::Link;
use serde::Serialize;
use std::path::PathBuf;
use std::time::Duration;

/// What decides the set-points (`--policy`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FlyPolicy {
    /// The robust table (Eq. 15).
    Robust,
    /// The nominal table (Eq. 7).
    Nominal,
    /// ArduPilot-like waypoint navigation (WPNAV_SPEED 10 m/s, WPNAV_ACCEL 2.5 m/s^2,
    /// corners at WPNAV_RADIUS 2 m).
    Wpnav,
    /// The conventional baseline: turn to the goal, fly at it, stop.
    Pursuit,
}

impl FlyPolicy {
    /// The table's policy (None: a baseline, no table).
    pub fn table(self) -> Option<automaton::PolicySpec> {
        match self {
            FlyPolicy::Robust => Some(automaton::PolicySpec::robust()),
            FlyPolicy::Nominal => Some(automaton::PolicySpec::nominal()),
            FlyPolicy::Wpnav | FlyPolicy::Pursuit => None,
        }
    }

    /// The name on the command line and in the summary (`policy`).
    pub fn name(self) -> &'static str {
        match self {
            FlyPolicy::Robust => "robust",
            FlyPolicy::Nominal => "nominal",
            FlyPolicy::Wpnav => "wpnav",
            FlyPolicy::Pursuit => "pursuit",
        }
    }
}

impl std::fmt::Display for FlyPolicy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// How to fly.
#[derive(Clone, Debug)]
pub struct FlyOptions {
    /// The mission file; None: download the mission from the vehicle.
    pub mission: Option<PathBuf>,
    pub connect: Option<String>,
    pub policy: FlyPolicy,
    pub table: Option<PathBuf>,
    /// The primitive library (`paper`, `envelope` or a file); None: the built-in envelope.
    pub library: Option<cost_tables::defaults::LibraryArg>,
    pub radius_m: f64,
    /// The hover table's goal radius, m (None: from the mission's acceptance radii, see
    /// `fly::tables::goal_radius_m`).
    pub goal_radius_m: Option<f64>,
    pub speedup: Option<f64>,
    pub max_range_m: f64,
    pub timeout_s: f64,
    pub system_id: u8,
    pub component_id: u8,
    /// Write the flight (CSV) and the flown path over the planned one (SVG) here.
    pub record: Option<PathBuf>,
    /// Control rate, Hz of vehicle time: the agent asks for state at this rate and answers
    /// every state message with a set-point.
    pub rate_hz: f64,
    /// Reach every waypoint in hover (no pass-through, see `guidance::Leg::pass_through`).
    pub stop_at_waypoints: bool,
    /// Longest wait for the vehicle to be flyable (heartbeat, home, position, pre-arm).
    pub ready_timeout: Duration,
    /// Fly the whole mission even if the journal says an earlier run reached waypoints.
    pub restart: bool,
    /// Build a pass-through table for every intermediate waypoint without a hold
    /// (`cost_tables::passthrough`) before take-off, cached like the others.
    pub pass_tables: bool,
    /// With `pass_tables`: take them from the precomputed family
    /// (`pass_tables::Family`, shared by every mission) instead of solving this mission's.
    pub pass_family: bool,
    /// How long after the take-off to wait for pass-through tables still building before
    /// flying without them (they are switched in when ready).
    pub pass_wait: Duration,
    /// Fly a mission with items of commands the agent does not fly, leaving them out
    /// with a warning each (else the mission is refused, listing them).
    pub skip_unsupported: bool,
    /// Aim the last seconds of straight approaches into pass-through waypoints' circles
    /// from the measured track (`guidance::aim`).
    pub aim: bool,
    /// Decisions led by the velocity error over this long, s (`guidance::lead`).
    pub lead_s: f64,
    /// Course frame: start the course heading, in hover, on the offset of the library's
    /// course lattice whose plan of the mission is quickest (`fly::align`).
    pub align_course: bool,
    /// Break near-ties between the table's two best actions by the open-loop plan of the
    /// next legs (`guidance::rollout`).
    pub rollout: bool,
    /// Stops at waypoints that end in hover by the autopilot's position controller
    /// (`guidance::reach`).
    pub stop_handover: bool,
    /// The vehicle's speed limit, m/s: the library's faster trims are left out (their own
    /// tables, cached apart), wpnav flies at most this. None: the library's envelope.
    pub max_speed_m_s: Option<f64>,
    /// MAVLink 2 signing (the bundled simulator gets the same key).
    pub signing: Option<crate::link::SigningArg>,
    /// A DO_JUMP that repeats for ever (-1) is followed until this lap.
    pub max_laps: u32,
}

/// Per-leg summary.
#[derive(Clone, Debug, Serialize)]
pub struct WaypointSummary {
    pub index: usize,
    pub reached: bool,
    /// Reached by an earlier run of the same mission (journal), not flown this time.
    pub earlier_run: bool,
    /// Jumped over: a ground station set a later mission item current before it was
    /// reached (MISSION_SET_CURRENT, `fly::current`).
    pub skipped: bool,
    pub flown_time_s: Option<f64>,
    /// The table's prediction of the leg (`guidance::LegResult::predicted_time_s`).
    pub predicted_time_s: Option<f64>,
    /// The table's time-to-go when the leg started ([`crate::guidance::LegResult`]).
    pub time_to_go_at_start_s: Option<f64>,
    pub error_m: Option<f64>,
    /// Reached under the capture fallback: the autopilot's position controller took it
    /// after no progress near it (`guidance::capture`).
    pub captured: bool,
    /// Passed through with a pass-through table in use at the entry into its radius
    /// (`guidance::LegResult::pass_table`); false for a hover-table leg, None if not flown.
    pub pass_table: Option<bool>,
    /// The largest sideways push of the aim into a pass-through waypoint's circle on
    /// this leg, m/s (`guidance::LegResult::aim_peak_m_s`); None if not flown.
    pub aim_peak_m_s: Option<f64>,
}

/// What `--json` prints.
#[derive(Clone, Debug, Serialize)]
pub struct FlightSummary {
    pub reached: bool,
    pub flight_time_s: f64,
    pub final_error_m: Option<f64>,
    pub policy: String,
    pub waypoints: Vec<WaypointSummary>,
    /// Waypoints the capture fallback took (`guidance::capture`).
    pub captures: usize,
    pub message: String,
    /// Samples from the link dropped as non-finite, out of range or off the clock.
    pub rejected_samples: crate::telemetry::Rejected,
    /// Where the set-up's wall time went.
    pub timings: SetupTimings,
    /// The mission's DO commands and conditions, in the order run, with the autopilot's
    /// answers ([`actions`]).
    pub actions: Vec<actions::ActionReport>,
    /// The last lap flown (1 without DO_JUMP).
    pub laps: u32,
    /// The hover table's goal radius, m (the last waypoint and holds are flown into it;
    /// None: a baseline flew, without a table).
    pub goal_radius_m: Option<f64>,
    /// How the mission started (`fly::align`; None: not planned, e.g. a body-frame
    /// library, `--no-align-course`, or a vehicle not hovering).
    pub start_plan: Option<StartPlan>,
}

/// The start `fly::align` chose: the course heading's offset from the yaw, deg (0: the
/// yaw itself), and the open-loop plan of the mission from there, s (`Guidance::
/// plan_legs_s`: each leg with the table it is flown with).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct StartPlan {
    pub course_offset_deg: f64,
    pub planned_mission_s: f64,
}

/// Wall-clock seconds from the start of `fly` (None: not reached): when the vehicle was
/// ready (position, home, pre-arm), when the hover table was (built or loaded), when the
/// vehicle was airborne in GUIDED, when the first mission set-point went out, and when
/// the pass-through tables were ready (after the first set-point: switched in during the
/// flight).
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct SetupTimings {
    pub vehicle_ready_s: Option<f64>,
    pub tables_ready_s: Option<f64>,
    pub airborne_s: Option<f64>,
    pub first_setpoint_s: Option<f64>,
    pub pass_tables_ready_s: Option<f64>,
    /// How long the vehicle waited for its pass-through tables after the take-off
    /// (holding its position once the wait outlasts a second), s of wall time; the
    /// mission's `flight_time_s` starts after it.
    pub pass_wait_s: Option<f64>,
}

pub fn estimate(link: &Link) -> Option<Estimate> {
    link.estimate()
}

impl FlightSummary {
    /// Interrupted (SIGINT or SIGTERM) before the flight began.
    pub fn interrupted(opts: &FlyOptions, timings: SetupTimings) -> FlightSummary {
        FlightSummary {
            reached: false,
            flight_time_s: 0.0,
            final_error_m: None,
            policy: opts.policy.to_string(),
            waypoints: Vec::new(),
            captures: 0,
            message: "interrupted during set-up".into(),
            rejected_samples: Default::default(),
            timings,
            actions: Vec::new(),
            laps: 0,
            goal_radius_m: None,
            start_plan: None,
        }
    }
}
