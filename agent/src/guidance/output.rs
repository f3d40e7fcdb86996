//! What a step of the guidance core returns: the set-point, what the core is doing, and the
//! leg it finished.

use automaton::Library;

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
    /// The autopilot's position controller captures the waypoint ([`capture`]).
    Capture,
    /// In hover just outside a waypoint's radius: a slow velocity straight at it
    /// (`guidance::reach`).
    Nudge,
    /// The stop at a waypoint that ends in hover, handed to the autopilot's position
    /// controller (`fly --stop-handover`, `guidance::reach`).
    Stop,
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
            Activity::Capture => "capture by the autopilot's position controller".into(),
            Activity::Nudge => "nudging into the waypoint's radius".into(),
            Activity::Stop => {
                "stopping at the waypoint by the autopilot's position controller".into()
            }
            Activity::Done => "done".into(),
        }
    }
}

/// A finished leg.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegResult {
    pub index: usize,
    pub flown_time_s: f64,
    /// The table's prediction for this leg, made at its first decision (a maneuver begun
    /// on the leg before may run until then): the time to that decision, plus the hover
    /// table's time-to-go there or, for a pass-through leg, the time its table's open-loop
    /// plan takes to enter the waypoint's circle (its value also holds the rest of the
    /// mission); a plan that does not enter: the start value less that table's value at
    /// the entry flown. A baseline's own estimate at the start.
    pub predicted_time_s: f64,
    /// The table's time-to-go when the leg started (a pass-through table's includes its
    /// terminal value: the time on from the entry into the radius to the next waypoint).
    pub time_to_go_at_start_s: f64,
    pub error_m: f64,
    /// Reached under the capture fallback ([`capture`]), not by the table.
    pub captured: bool,
    /// Passed through with a pass-through table (a family member or the mission's own) in
    /// use at the entry; false: the hover table (a stop, or its look-ahead).
    pub pass_table: bool,
    /// The largest sideways push the aim into the circle added on this leg, m/s
    /// (`guidance::aim`; 0: none).
    pub aim_peak_m_s: f64,
}

/// A GUIDED position set-point: where the autopilot's own position controller should
/// hold the vehicle (local NED from home, altitude up, heading held).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionTarget {
    pub north_m: f64,
    pub east_m: f64,
    pub alt_m: f64,
    pub heading_rad: f64,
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
    /// Under the capture fallback: the position set-point to send instead of `setpoint`
    /// (which then holds the in-process stand-in's velocity, for vehicles that take
    /// velocity only).
    pub position_target: Option<PositionTarget>,
    /// Set on the step a maneuver with a course step starts (course frame, rad,
    /// clockwise; `Maneuver::course_step_deg`): the command frame's course steps by it
    /// before `setpoint` goes out. 0 on every other step.
    pub course_step_rad: f64,
}
