//! Aiming into a pass-through waypoint's circle on the last seconds of the approach (issue
//! 24). The table plans the entry at the edge of its circle (0.8 of the radius: it is
//! time-optimal to graze it), from the library's nominal maneuvers. The vehicle flown is
//! not nominal: on ArduPilot's SITL the near misses of pass-through waypoints at 4.7-6.3
//! m/s (closest approach 1.03-1.5 m of a 1 m radius, then a stop and a return, 5-10 s)
//! were already on the straight line of the measured velocity 1-2 s before (1.06-1.52 m
//! off), in straight flight: a track displaced sideways from the plan.
//!
//! So, on a pass-through leg, while the command is straight (no turn rate) and the vehicle
//! flies along it (its velocity within [`AIM_ALIGN_RAD`] of the command's direction: not
//! in the transient of a course step), the core extrapolates the measured velocity to the
//! closest approach. If that misses [`AIM_TARGET`] of the radius, but by less than
//! [`AIM_MAX_MISS`] radii (a near miss, not a waypoint off to the side, which is the
//! table's), within [`AIM_HORIZON_S`], it adds a sideways velocity toward the waypoint
//! that closes the gap by then (at most [`AIM_MAX_M_S`]), by turning the set-point toward
//! it at the same speed (so no speed limit is exceeded). Recomputed every step from the
//! measured state, it fades as the track comes in. The table's maneuvers are otherwise
//! flown as planned; the next decision sees the state flown.

use super::{Activity, Estimate, Guidance, Output};
use automaton::frame::{heading_frame_from_ned, ned_from_heading_frame};

/// The closest approach aimed at, as a share of the radius (inside the table's 0.8).
pub const AIM_TARGET: f64 = 0.5;
/// A closest approach farther than this many radii is not a near miss: no push.
pub const AIM_MAX_MISS: f64 = 2.0;
/// Largest angle between the measured velocity and the commanded one for a push, rad.
pub const AIM_ALIGN_RAD: f64 = 0.2;
/// How far ahead of the closest approach the aim acts, s.
pub const AIM_HORIZON_S: f64 = 2.5;
/// Below this speed the approach is the table's own (a slow one turns onto the waypoint),
/// m/s.
pub const AIM_MIN_SPEED_M_S: f64 = 2.0;
/// The largest sideways velocity added, m/s.
pub const AIM_MAX_M_S: f64 = 1.0;
/// The time to the closest approach is taken as at least this, s: nearer, the velocity
/// control system has no time left to respond, and a large command would only disturb
/// the next leg.
pub const AIM_MIN_TIME_S: f64 = 0.5;

/// The closest approach to (north, east) of the straight line along the estimate's
/// velocity: (time to it, s; the miss vector from it to the waypoint, north and east, m).
/// None when moving slower than [`AIM_MIN_SPEED_M_S`] or away from the waypoint.
pub fn closest_approach(est: &Estimate, north_m: f64, east_m: f64) -> Option<(f64, (f64, f64))> {
    let (vn, ve) = ned_from_heading_frame(est.heading_rad, est.u_m_s, est.v_m_s);
    let speed2 = vn * vn + ve * ve;
    if speed2 < AIM_MIN_SPEED_M_S * AIM_MIN_SPEED_M_S {
        return None;
    }
    let (pn, pe) = (north_m - est.north_m, east_m - est.east_m);
    let t = (pn * vn + pe * ve) / speed2;
    (t > 0.0).then_some((t, (pn - vn * t, pe - ve * t)))
}

/// The sideways velocity to add, in the estimate's heading frame (forward, right), m/s,
/// for a waypoint at (north, east) with `radius_m`, while the command is `cmd` (forward,
/// right, m/s, the same frame): zero unless the vehicle flies along the command and the
/// closest approach within [`AIM_HORIZON_S`] is a near miss (outside [`AIM_TARGET`] of
/// the radius, inside [`AIM_MAX_MISS`] radii).
pub fn aim_velocity(
    est: &Estimate,
    cmd: (f64, f64),
    (north_m, east_m): (f64, f64),
    radius_m: f64,
) -> (f64, f64) {
    let off_command = automaton::frame::wrap_pi(cmd.1.atan2(cmd.0) - est.v_m_s.atan2(est.u_m_s));
    if cmd.0.hypot(cmd.1) < 0.5 * AIM_MIN_SPEED_M_S || off_command.abs() > AIM_ALIGN_RAD {
        return (0.0, 0.0);
    }
    let Some((t, (mn, me))) = closest_approach(est, north_m, east_m) else {
        return (0.0, 0.0);
    };
    let miss = mn.hypot(me);
    let gap = miss - AIM_TARGET * radius_m;
    if t > AIM_HORIZON_S || gap <= 0.0 || miss > AIM_MAX_MISS * radius_m {
        return (0.0, 0.0);
    }
    let speed = (gap / t.max(AIM_MIN_TIME_S)).min(AIM_MAX_M_S);
    heading_frame_from_ned(est.heading_rad, mn / miss * speed, me / miss * speed)
}

impl<'a> Guidance<'a> {
    /// Whether to aim into pass-through waypoints' circles on the last seconds of the
    /// approach (this module; off by default, tables only).
    pub fn with_aim(mut self, on: bool) -> Self {
        self.aim = on;
        self
    }

    /// On a pass-through leg flown by a table, while the command is straight: the
    /// set-point turned toward the sideways push of [`aim_velocity`], its speed kept (the
    /// trim's, within `--max-speed` and DO_CHANGE_SPEED limits); not on the step a course
    /// step starts, whose frame turns before the set-point goes out.
    pub(super) fn aim_into_pass(&mut self, est: &Estimate, out: &mut Output) {
        let flown_by_table = matches!(
            out.activity,
            Activity::Coast { .. } | Activity::Maneuver { .. }
        );
        let straight = out.setpoint.r_rad_s.abs() < 1e-9 && out.course_step_rad == 0.0;
        if !self.aim || self.policy.is_none() || !flown_by_table || !straight {
            return;
        }
        let k = out.leg;
        if k >= self.legs.len() || !self.leg_passes(k) {
            return;
        }
        let leg = self.legs[k];
        let cmd = (out.setpoint.u_m_s, out.setpoint.v_m_s);
        let (du, dv) = aim_velocity(est, cmd, (leg.north_m, leg.east_m), leg.radius_m);
        let (u, v) = (cmd.0 + du, cmd.1 + dv);
        let scale = cmd.0.hypot(cmd.1) / u.hypot(v);
        if !scale.is_finite() {
            return;
        }
        out.setpoint.u_m_s = u * scale;
        out.setpoint.v_m_s = v * scale;
        let change = (out.setpoint.u_m_s - cmd.0).hypot(out.setpoint.v_m_s - cmd.1);
        self.aim_peak_m_s = self.aim_peak_m_s.max(change);
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// An estimate at (north, east) with heading and (u, v), not turning (also `lead`'s).
    pub(in crate::guidance) fn flying(
        north_m: f64,
        east_m: f64,
        heading_rad: f64,
        u: f64,
        v: f64,
    ) -> Estimate {
        Estimate {
            t_s: 0.0,
            north_m,
            east_m,
            alt_m: 10.0,
            heading_rad,
            u_m_s: u,
            v_m_s: v,
            r_rad_s: 0.0,
        }
    }

    #[test]
    fn a_track_passing_wide_is_pushed_toward_the_waypoint_sideways() {
        // North at 5 m/s, 10 m short of a waypoint 1.3 m to the east: the line misses a
        // 1 m radius. The push is to the right, at right angles to the track: 0.8 m to
        // close in 2 s.
        let e = flying(0.0, 0.0, 0.0, 5.0, 0.0);
        let (t, (mn, me)) = closest_approach(&e, 10.0, 1.3).unwrap();
        assert!((t - 2.0).abs() < 1e-12 && mn.abs() < 1e-12 && (me - 1.3).abs() < 1e-12);
        let (du, dv) = aim_velocity(&e, (5.0, 0.0), (10.0, 1.3), 1.0);
        assert!(du.abs() < 1e-12 && (dv - 0.4).abs() < 1e-12, "{du} {dv}");
        // The same seen from a vehicle facing east whose velocity is north (course and
        // nose differ): the push is east, which is its forward.
        let e = flying(0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0, -5.0);
        let (du, dv) = aim_velocity(&e, (0.0, -5.0), (10.0, 1.3), 1.0);
        assert!((du - 0.4).abs() < 1e-9 && dv.abs() < 1e-9, "{du} {dv}");
    }

    #[test]
    fn on_target_far_slow_or_past_there_is_no_push() {
        let e = flying(0.0, 0.0, 0.0, 5.0, 0.0);
        assert_eq!(
            aim_velocity(&e, (5.0, 0.0), (10.0, 0.4), 1.0),
            (0.0, 0.0),
            "inside the target"
        );
        assert_eq!(
            aim_velocity(&e, (5.0, 0.0), (20.0, 1.3), 1.0),
            (0.0, 0.0),
            "4 s away"
        );
        assert_eq!(
            aim_velocity(&e, (5.0, 0.0), (-3.0, 1.3), 1.0),
            (0.0, 0.0),
            "behind"
        );
        // A waypoint off to the side (the next of a corner, 18 m to the right) is the
        // table's to turn to, not a near miss.
        assert_eq!(
            aim_velocity(&e, (5.0, 0.0), (1.7, 18.0), 1.0),
            (0.0, 0.0),
            "aside"
        );
        // In a course step's transient the velocity is still the old course's: the line
        // says nothing about where the vehicle goes.
        let stepping = flying(0.0, 0.0, 0.0, 3.8, 3.7);
        assert_eq!(
            aim_velocity(&stepping, (2.1, -0.1), (6.0, 5.0), 1.0),
            (0.0, 0.0),
            "step"
        );
        assert_eq!(
            aim_velocity(&e, (0.3, 0.0), (10.0, 1.3), 1.0),
            (0.0, 0.0),
            "to hover"
        );
        let slow = flying(0.0, 0.0, 0.0, 1.5, 0.0);
        assert_eq!(
            aim_velocity(&slow, (5.0, 0.0), (3.0, 1.3), 1.0),
            (0.0, 0.0),
            "slow"
        );
    }

    #[test]
    fn the_push_is_bounded_close_in() {
        // 0.3 s away and 1.9 m off: at most the limit.
        let e = flying(0.0, 0.0, 0.0, 6.0, 0.0);
        let (_, dv) = aim_velocity(&e, (5.0, 0.0), (1.8, 1.9), 1.0);
        assert_eq!(dv, AIM_MAX_M_S);
        // 0.1 s away, 0.9 m off: closes over AIM_MIN_TIME_S, not 0.1 s.
        let (_, dv) = aim_velocity(&e, (5.0, 0.0), (0.6, 0.9), 1.0);
        assert!((dv - 0.4 / AIM_MIN_TIME_S).abs() < 1e-9, "{dv}");
    }
}
