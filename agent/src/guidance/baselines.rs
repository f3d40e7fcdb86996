//! The baselines the maneuver automaton is compared with, on the same guidance core: the
//! pursuit baseline of the paper's comparison and the ArduPilot-like waypoint navigation
//! (`crate::wpnav`).

use super::*;
use crate::wpnav::Track;

/// Pursuit baseline: heading gain (1/s), turn-rate limit, alignment before flying forward,
/// and the deceleration it plans its stop with (the velocity loop stops from 3 m/s in about
/// 4 s, so 0.5 m/s^2 leaves margin).
pub const PURSUIT_YAW_GAIN: f64 = 1.0;
pub const PURSUIT_RATE_RAD_S: f64 = 0.6;
pub const PURSUIT_ALIGN_RAD: f64 = 0.5;
pub const PURSUIT_DECEL_M_S2: f64 = 0.5;

impl<'a> Guidance<'a> {
    /// The conventional baseline the paper's method is compared with: turn toward the goal
    /// (on the spot while it is more than [`PURSUIT_ALIGN_RAD`] off the nose), fly at it at the
    /// fastest forward trim speed, slow down so as to stop at it (deceleration
    /// [`PURSUIT_DECEL_M_S2`]), hover. Reached inside the radius once [`stopped`] (0.3 m/s
    /// or less, as the core and AUTO are timed).
    pub fn pursuit(lib: &'a Library, legs: Vec<Leg>, dt_s: f64) -> Self {
        Self::with_policy(None, lib, legs, dt_s)
    }

    /// The ArduPilot-like waypoint-navigation baseline (`crate::wpnav`).
    pub fn wpnav(lib: &'a Library, legs: Vec<Leg>, dt_s: f64, params: WpnavParams) -> Self {
        let mut g = Self::pursuit(lib, legs, dt_s);
        g.wpnav = Some(params);
        g
    }

    pub(super) fn wpnav_step(&mut self, est: &Estimate, p: WpnavParams) -> Output {
        let leg = self.legs[self.leg];
        let pose = Pose::new(est.north_m, est.east_m, est.heading_rad);
        let (d, _) = pose.relative_goal(leg.north_m, leg.east_m);
        if let Phase::Holding { until_s } = self.phase {
            // After the hold the track starts again from where the vehicle is.
            self.wpnav_track = None;
            return self.hold(est, d, until_s);
        }
        let pos = [est.north_m, est.east_m];
        let stale = self
            .wpnav_track
            .as_ref()
            .is_none_or(|(first, _, track)| self.leg < *first || self.leg - first >= track.len());
        if stale {
            // From here through the waypoints flown without stopping, to the next stop.
            let mut waypoints = Vec::new();
            for k in self.leg..self.legs.len() {
                let fast = self.leg_passes(k);
                waypoints.push(([self.legs[k].north_m, self.legs[k].east_m], fast));
                if !fast {
                    break;
                }
            }
            self.wpnav_track = Some((self.leg, est.t_s, Track::new(pos, &waypoints, p)));
        }
        let (first, last_t, track) = self.wpnav_track.as_mut().expect("built above");
        let k = self.leg - *first;
        let (vn, ve) =
            automaton::frame::ned_from_heading_frame(est.heading_rad, est.u_m_s, est.v_m_s);
        let vel = [vn, ve];
        let target = track.advance(est.t_s - *last_t, pos, vel);
        *last_t = est.t_s;
        let done = track.leg_done(k);
        let remaining_s = track.remaining_s(k);
        let start = *self
            .leg_start
            .get_or_insert(LegStart::baseline(est.t_s, remaining_s));
        let (t0, predicted) = (start.t_s, start.time_to_go_s);
        let reached = if self.passes() {
            done
        } else {
            d <= leg.radius_m && stopped(est)
        };
        if reached && !self.reached_this_step {
            return self.reach(est, d, t0, (predicted, predicted));
        }
        let (u, v, r) = crate::wpnav::follow(&p, &target, pos, est.heading_rad);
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
            time_to_go_s: remaining_s,
            reached: None,
            position_target: None,
            course_step_rad: 0.0,
        }
    }

    pub(super) fn pursuit_step(&mut self, est: &Estimate) -> Output {
        let leg = self.legs[self.leg];
        let pose = Pose::new(est.north_m, est.east_m, est.heading_rad);
        let (d, b) = pose.relative_goal(leg.north_m, leg.east_m);
        let v_max = self.lib.max_speed_m_s().min(3.0);
        let eta = d / v_max + b.abs() / PURSUIT_RATE_RAD_S;
        let start = *self
            .leg_start
            .get_or_insert(LegStart::baseline(est.t_s, eta));
        let (t0, predicted) = (start.t_s, start.time_to_go_s);
        if let Phase::Holding { until_s } = self.phase {
            return self.hold(est, d, until_s);
        }
        if d <= leg.radius_m && (stopped(est) || self.passes()) && !self.reached_this_step {
            return self.reach(est, d, t0, (predicted, predicted));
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
            position_target: None,
            course_step_rad: 0.0,
        }
    }
}
