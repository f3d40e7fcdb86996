//! Leading the table's decisions by the velocity error (issue 24). The table decides from
//! (distance, bearing, trim) as if the vehicle flew the trim's mean velocity. It does not
//! quite: on ArduPilot's SITL a maneuver ends with the velocity inside the settling band
//! (0.3 m/s) but not on the trim, and after a course step the vehicle drifts 0.25 m/s
//! sideways for seconds. The velocity control system takes such an error out over a
//! fraction of a second; until then it moves the vehicle on. A stop from 2.35 m/s in the
//! 2 m/s trim runs 0.3 m longer than the table's ((v^2 - v_trim^2) / 2a at ArduPilot's
//! 2.5 m/s^2), which put the zigzag's last stop 1.33 m past its waypoint; the sideways
//! drift is what made pass-through waypoints missed by 0.05-0.25 m.
//!
//! So the table decides from where the error is taking the vehicle: the position moved by
//! the velocity error times a lead time ([`led_position`]). The maneuver flown, the reach
//! and the capture still see the vehicle where it is.

use super::{Estimate, Guidance};
use automaton::frame::ned_from_heading_frame;

/// Largest lead, m: a glitch in the measured velocity moves the decision no farther.
pub const MAX_LEAD_M: f64 = 1.5;

/// The (north, east) the table decides from: the estimate's position moved by its velocity
/// error from the trim's mean velocity (`trim_u`, `trim_v`, m/s, in the estimate's
/// heading frame) times `lead_s`, at most [`MAX_LEAD_M`].
pub fn led_position(est: &Estimate, (trim_u, trim_v): (f64, f64), lead_s: f64) -> (f64, f64) {
    let (dn, de) = ned_from_heading_frame(est.heading_rad, est.u_m_s - trim_u, est.v_m_s - trim_v);
    let (mut on, mut oe) = (dn * lead_s, de * lead_s);
    let n = on.hypot(oe);
    if n > MAX_LEAD_M {
        (on, oe) = (on * MAX_LEAD_M / n, oe * MAX_LEAD_M / n);
    }
    (est.north_m + on, est.east_m + oe)
}

impl Guidance<'_> {
    /// Decide from the position led by the velocity error over `lead_s` ([`led_position`];
    /// 0, the default: from the position).
    pub fn with_lead(mut self, lead_s: f64) -> Self {
        self.lead_s = if lead_s.is_finite() {
            lead_s.max(0.0)
        } else {
            0.0
        };
        self
    }

    /// The position the table decides from in trim `q`.
    pub(super) fn decision_position(&self, est: &Estimate, q: usize) -> (f64, f64) {
        let t = &self.lib.trims[q];
        led_position(est, (t.u, t.v), self.lead_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn est(heading_rad: f64, u: f64, v: f64) -> Estimate {
        crate::guidance::aim::tests::flying(10.0, -5.0, heading_rad, u, v)
    }

    #[test]
    fn the_decision_leads_by_the_velocity_error_in_ned() {
        // Heading east at 2.35 m/s in the 2 m/s trim, drifting 0.2 m/s right (south).
        let (n, e) = led_position(
            &est(std::f64::consts::FRAC_PI_2, 2.35, 0.2),
            (2.0, 0.0),
            1.0,
        );
        assert!((e - (-5.0 + 0.35)).abs() < 1e-12, "{e}");
        assert!((n - (10.0 - 0.2)).abs() < 1e-12, "{n}");
        // On the trim, or with no lead: where it is.
        assert_eq!(
            led_position(&est(0.3, 2.0, 0.0), (2.0, 0.0), 1.0),
            (10.0, -5.0)
        );
        assert_eq!(
            led_position(&est(0.3, 5.0, 1.0), (2.0, 0.0), 0.0),
            (10.0, -5.0)
        );
    }

    #[test]
    fn a_glitch_leads_no_farther_than_the_bound() {
        let (n, e) = led_position(&est(0.0, 30.0, 0.0), (2.0, 0.0), 1.0);
        assert!(((n - 10.0).hypot(e + 5.0) - MAX_LEAD_M).abs() < 1e-12);
    }
}
