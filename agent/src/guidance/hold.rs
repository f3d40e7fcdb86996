//! Holds at a waypoint: the hover for the leg's hold time, the heading a mission's
//! CONDITION_YAW turns the nose to there, and a ground station's jump to another leg,
//! which also ends an unlimited loiter.

use super::{Activity, Estimate, Guidance, Output, Phase, Setpoint};

/// A heading to turn to in hover at a waypoint: a mission's CONDITION_YAW. ArduCopter
/// turns the nose while it flies the leg; the table's primitives fly with their own
/// heading, so the turn is made where the leg ends, in hover, and the hold lasts until
/// the nose is within [`HEADING_REACHED_RAD`] of it (ArduPilot's `reached_fixed_yaw`
/// tolerance), and at least the leg's hold time. It turns the shorter way.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeadingGoal {
    /// Clockwise from north, or from the heading at the waypoint when `relative` (then
    /// negative turns counter-clockwise).
    pub angle_rad: f64,
    pub relative: bool,
    /// None: [`HOLD_TURN_RATE_MAX`] or the library's fastest turn, whichever is slower.
    pub rate_rad_s: Option<f64>,
}

/// Heading error within which a hold's heading is reached (2 degrees, ArduCopter's
/// `AutoYaw::reached_fixed_yaw`).
pub const HEADING_REACHED_RAD: f64 = 2.0 * std::f64::consts::PI / 180.0;
/// Fastest turn in a hold, rad/s (ArduCopter's AUTO_YAW_SLEW_RATE, 60 deg/s).
pub const HOLD_TURN_RATE_MAX: f64 = std::f64::consts::PI / 3.0;
/// Turn rate per rad of heading error in a hold, 1/s.
const HOLD_HEADING_GAIN: f64 = 1.5;

/// The turn rate toward `target_rad` from `heading_rad` at most `rate_rad_s`, and whether
/// the heading is reached.
pub fn heading_hold(heading_rad: f64, target_rad: f64, rate_rad_s: f64) -> (f64, bool) {
    let err = automaton::frame::wrap_pi(target_rad - heading_rad);
    (
        (HOLD_HEADING_GAIN * err).clamp(-rate_rad_s, rate_rad_s),
        err.abs() < HEADING_REACHED_RAD,
    )
}

impl Guidance<'_> {
    /// Hover at a reached waypoint until the hold ends, then the next leg.
    pub(super) fn hold(&mut self, est: &Estimate, d: f64, until_s: f64) -> Output {
        let (r_rad_s, aligned) = match self.hold_heading {
            Some((target, rate)) => heading_hold(est.heading_rad, target, rate),
            None => (0.0, true),
        };
        if est.t_s < until_s || !aligned {
            let alt_m = self.legs[self.leg].alt_m;
            return Output {
                setpoint: Setpoint {
                    u_m_s: 0.0,
                    v_m_s: 0.0,
                    alt_m,
                    r_rad_s,
                },
                activity: Activity::Holding { until_s },
                leg: self.leg,
                distance_m: d,
                time_to_go_s: 0.0,
                reached: None,
                position_target: None,
                course_step_rad: 0.0,
            };
        }
        self.phase = Phase::Coast;
        self.hold_heading = None;
        self.start_leg(self.leg + 1);
        self.step_inner(est)
    }

    /// Leg `k` becomes the active one, afresh: its prediction, the round-trip guard, the
    /// look-ahead, the capture watch and the aim's peak start again (after a waypoint, a
    /// hold, or a ground station's jump).
    pub(super) fn start_leg(&mut self, k: usize) {
        self.leg = k;
        self.leg_start = None;
        self.guard.clear();
        self.aiming_next = false;
        self.capture = super::capture::CaptureWatch::default();
        self.aim_peak_m_s = 0.0;
        self.nudging = false;
        self.stopping = false;
    }

    /// The flight goes on at leg `k` (0-based over this core's legs) from where the
    /// vehicle is, as AUTO does when a ground station sets another mission item current
    /// (`AP_Mission::set_current_cmd`): a hold, an unlimited loiter's too, ends at once, and
    /// leg `k` starts afresh, as a flight does, from the trim nearest to the measured
    /// motion (its prediction, the round-trip guard, the capture watch too). A running
    /// maneuver is given up: a jump is the operator's, and the hover-to-10 m/s one alone
    /// runs 5 s, 40 m on the way to the old waypoint. The legs in between are not flown.
    pub fn jump_to_leg(&mut self, k: usize) {
        self.phase = Phase::Coast;
        self.trim = None;
        self.hold_heading = None;
        self.start_leg(k.min(self.legs.len()));
    }
}
