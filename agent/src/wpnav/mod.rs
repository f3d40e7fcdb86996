//! `--policy wpnav`: an ArduPilot-like waypoint-navigation baseline, so that the table
//! policies are compared with what an ArduCopter user would fly on the same vehicle
//! (issue 11). It follows ArduPilot's AUTO waypoint navigation as AC_WPNav and
//! AP_Math/SCurve implement it (read from ArduPilot's source, not copied):
//!
//! - Each leg is a rest-to-rest jerk-limited ("S-curve") speed profile along the straight
//!   line to the waypoint, limited by WPNAV_SPEED, WPNAV_ACCEL and WPNAV_JERK ([`SCurve`]).
//! - At an intermediate waypoint without a delay ("fast waypoint") the next leg's profile
//!   starts while this one decelerates, so that the two add up to a blended corner: it
//!   starts once this leg is decelerating, will end before the next has finished
//!   accelerating, and the blended state at the turn's mid point is within WPNAV_RADIUS of
//!   the waypoint, slower than both legs' speed limits and under the cornering
//!   acceleration WPNAV_ACCEL_C (0: twice WPNAV_ACCEL) ([`Track`]). The waypoint is done
//!   once the next leg has run for as long as this one had left (half-way through the
//!   turn), wherever the vehicle is: ArduPilot too moves on there, whatever the mission's
//!   acceptance radius.
//! - The target's time runs slower when the vehicle falls behind it (AC_WPNav's track
//!   scaler, time constant WPNAV_ACCEL / WPNAV_JERK), and the vehicle is commanded the
//!   target's velocity plus PSC_POSXY_P times the position error (AC_PosControl's
//!   feed-forward and position loop), nose along the target's velocity (WP_YAW_BEHAVIOR
//!   2, at most ATC_RATE_Y_MAX).
//!
//! Simplification: ArduPilot's jerk phases are raised-cosine (snap-limited, about 0.3 s
//! of ramp at the defaults); ours are constant-jerk, so this baseline is a little faster
//! than ArduPilot, never slower.

use automaton::frame::{heading_frame_from_ned, wrap_pi};

/// The baseline's parameters, ArduCopter's defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WpnavParams {
    /// WPNAV_SPEED, m/s (ArduCopter: 1000 cm/s).
    pub speed_m_s: f64,
    /// WPNAV_ACCEL, m/s^2 (ArduCopter 4.x: 250 cm/s^2).
    pub accel_m_s2: f64,
    /// WPNAV_JERK, m/s^3 (ArduCopter 4.1 on: 1 m/s^3).
    pub jerk_m_s3: f64,
    /// WPNAV_ACCEL_C, m/s^2 (ArduCopter: 0, meaning twice WPNAV_ACCEL).
    pub corner_accel_m_s2: f64,
    /// WPNAV_RADIUS, m (ArduCopter: 200 cm).
    pub radius_m: f64,
    /// PSC_POSXY_P, 1/s (ArduCopter: 1).
    pub pos_p_1_s: f64,
    /// Yaw-rate limit, rad/s (our ATC_RATE_Y_MAX, 90 deg/s).
    pub yaw_rate_rad_s: f64,
}

impl Default for WpnavParams {
    fn default() -> Self {
        WpnavParams {
            speed_m_s: 10.0,
            accel_m_s2: 2.5,
            jerk_m_s3: 1.0,
            corner_accel_m_s2: 5.0,
            radius_m: 2.0,
            pos_p_1_s: 1.0,
            yaw_rate_rad_s: 90f64.to_radians(),
        }
    }
}

impl WpnavParams {
    /// With WPNAV_SPEED at most `max_m_s` (the vehicle's speed limit), if given.
    pub fn capped(mut self, max_m_s: Option<f64>) -> Self {
        if let Some(v) = max_m_s {
            self.speed_m_s = self.speed_m_s.min(v);
        }
        self
    }
}

/// Heading gain toward the target's direction of travel, 1/s.
const YAW_GAIN: f64 = 2.0;

/// A rest-to-rest jerk-limited speed profile over a straight leg: seven constant-jerk
/// phases (jerk up, constant acceleration, jerk down, cruise, and the mirror image),
/// with speed, acceleration and jerk at most the limits. Pure; no allocation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SCurve {
    length_m: f64,
    /// Per phase: start time (s), jerk (m/s^3), and the state at its start (position m,
    /// speed m/s, acceleration m/s^2).
    start_s: [f64; 8],
    jerk: [f64; 7],
    state: [[f64; 3]; 8],
}

/// Jerk and constant-acceleration phase durations to reach `v` from rest (or stop from it)
/// with acceleration `a` and jerk `j`: (t_jerk, t_accel).
fn ramp_s(v: f64, a: f64, j: f64) -> (f64, f64) {
    if v * j >= a * a {
        (a / j, v / a - a / j)
    } else {
        ((v / j).sqrt(), 0.0)
    }
}

/// Distance covered while reaching `v` from rest: the ramp is symmetric in time, so the
/// mean speed is v / 2.
fn ramp_m(v: f64, a: f64, j: f64) -> f64 {
    let (tj, ta) = ramp_s(v, a, j);
    0.5 * v * (2.0 * tj + ta)
}

impl SCurve {
    /// The fastest profile over `length_m` within the limits: cruise at `speed_m_s` if the
    /// leg is long enough, else the peak speed at which accelerating and stopping fill it.
    pub fn new(length_m: f64, speed_m_s: f64, accel_m_s2: f64, jerk_m_s3: f64) -> Self {
        let (a, j) = (accel_m_s2, jerk_m_s3);
        let length_m = length_m.max(0.0);
        let peak = if 2.0 * ramp_m(speed_m_s, a, j) <= length_m {
            speed_m_s
        } else {
            // 2 ramp_m(v) grows with v: bisect for 2 ramp_m(v) = L.
            let (mut lo, mut hi) = (0.0, speed_m_s);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if 2.0 * ramp_m(mid, a, j) > length_m {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            lo
        };
        let (tj, ta) = ramp_s(peak, a, j);
        let cruise_s = if peak > 0.0 {
            (length_m - 2.0 * ramp_m(peak, a, j)).max(0.0) / peak
        } else {
            0.0
        };
        let durations = [tj, ta, tj, cruise_s, tj, ta, tj];
        let jerk = [j, 0.0, -j, 0.0, -j, 0.0, j];
        let mut start_s = [0.0; 8];
        let mut state = [[0.0; 3]; 8];
        for k in 0..7 {
            start_s[k + 1] = start_s[k] + durations[k];
            state[k + 1] = integrate(state[k], jerk[k], durations[k]);
        }
        SCurve {
            length_m,
            start_s,
            jerk,
            state,
        }
    }

    pub fn length_m(&self) -> f64 {
        self.length_m
    }

    pub fn duration_s(&self) -> f64 {
        self.start_s[7]
    }

    /// When the acceleration ends (cruise or deceleration begins), s.
    pub fn accel_end_s(&self) -> f64 {
        self.start_s[3]
    }

    /// When the deceleration begins, s.
    pub fn decel_start_s(&self) -> f64 {
        self.start_s[4]
    }

    /// Position along the leg (m), speed (m/s) and acceleration (m/s^2) at time `t_s`.
    pub fn at(&self, t_s: f64) -> [f64; 3] {
        if t_s <= 0.0 {
            return [0.0; 3];
        }
        if t_s >= self.duration_s() {
            return [self.length_m, 0.0, 0.0];
        }
        let k = (0..7).rev().find(|&k| t_s >= self.start_s[k]).unwrap_or(0);
        let [s, v, a] = integrate(self.state[k], self.jerk[k], t_s - self.start_s[k]);
        [s.min(self.length_m), v.max(0.0), a]
    }
}

/// State (position, speed, acceleration) after `dt` at constant jerk `j`.
fn integrate([s, v, a]: [f64; 3], j: f64, dt: f64) -> [f64; 3] {
    [
        s + v * dt + a * dt * dt / 2.0 + j * dt * dt * dt / 6.0,
        v + a * dt + j * dt * dt / 2.0,
        a + j * dt,
    ]
}

/// The target's position (north, east), m, velocity, m/s, and acceleration, m/s^2.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Target {
    pub pos: [f64; 2],
    pub vel: [f64; 2],
    pub accel: [f64; 2],
}

#[derive(Clone, Copy, Debug)]
struct TrackLeg {
    dir: [f64; 2],
    curve: SCurve,
    /// Track time at which this leg's profile starts; None: not yet.
    start_s: Option<f64>,
    /// Whether the next leg may start before this one ends (a fast waypoint).
    fast: bool,
}

/// The position target along a chain of legs: the sum of every started leg's S-curve
/// along its own direction, each next leg started by ArduPilot's corner rule (see the
/// module's doc). The chain ends at the first waypoint that is not fast (a hold, or the
/// mission's last).
#[derive(Clone, Debug)]
pub struct Track {
    origin: [f64; 2],
    legs: Vec<TrackLeg>,
    t_s: f64,
    scale: f64,
    params: WpnavParams,
}

impl Track {
    /// From `from` (north, east) through `waypoints`: (north, east) and whether it is a
    /// fast waypoint. The first leg starts now.
    pub fn new(from: [f64; 2], waypoints: &[([f64; 2], bool)], params: WpnavParams) -> Self {
        let mut prev = from;
        let mut legs = Vec::with_capacity(waypoints.len());
        for &(wp, fast) in waypoints {
            let (dn, de) = (wp[0] - prev[0], wp[1] - prev[1]);
            let length = dn.hypot(de);
            let dir = if length > 1e-9 {
                [dn / length, de / length]
            } else {
                [0.0, 0.0]
            };
            legs.push(TrackLeg {
                dir,
                curve: SCurve::new(
                    length,
                    params.speed_m_s,
                    params.accel_m_s2,
                    params.jerk_m_s3,
                ),
                start_s: None,
                fast,
            });
            prev = wp;
        }
        if let Some(first) = legs.first_mut() {
            first.start_s = Some(0.0);
        }
        Track {
            origin: from,
            legs,
            t_s: 0.0,
            scale: 1.0,
            params,
        }
    }

    /// The summed target at track time `t_s`.
    fn target_at(&self, t_s: f64) -> Target {
        let mut out = Target {
            pos: self.origin,
            ..Target::default()
        };
        for leg in &self.legs {
            let Some(t0) = leg.start_s else { break };
            let [s, v, a] = leg.curve.at(t_s - t0);
            for i in 0..2 {
                out.pos[i] += leg.dir[i] * s;
                out.vel[i] += leg.dir[i] * v;
                out.accel[i] += leg.dir[i] * a;
            }
        }
        out
    }

    /// The target now.
    pub fn target(&self) -> Target {
        self.target_at(self.t_s)
    }

    /// Advances the target by `dt_s` of vehicle time, slowed when the vehicle at `pos`,
    /// `vel` (north, east) lags behind it, and starts the next leg when the corner rule
    /// allows; returns the new target.
    pub fn advance(&mut self, dt_s: f64, pos: [f64; 2], vel: [f64; 2]) -> Target {
        let now = self.target();
        let speed = now.vel[0].hypot(now.vel[1]);
        let scale = if speed > 1e-6 {
            let dir = [now.vel[0] / speed, now.vel[1] / speed];
            let error = (now.pos[0] - pos[0]) * dir[0] + (now.pos[1] - pos[1]) * dir[1];
            let along = vel[0] * dir[0] + vel[1] * dir[1];
            (0.05 + (along - self.params.pos_p_1_s * error) / speed).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let tc_s = self.params.accel_m_s2 / self.params.jerk_m_s3;
        self.scale += (scale - self.scale) * (dt_s / tc_s).min(1.0);
        self.t_s += dt_s.max(0.0) * self.scale;
        self.start_next_leg();
        self.target()
    }

    /// ArduPilot's corner rule (SCurve::advance_target_along_track) for the last started
    /// leg, if it is fast and the next has not started.
    fn start_next_leg(&mut self) {
        let Some(k) = self.legs.iter().rposition(|l| l.start_s.is_some()) else {
            return;
        };
        if !self.legs[k].fast || k + 1 >= self.legs.len() {
            return;
        }
        let (this, next) = (self.legs[k], self.legs[k + 1]);
        let elapsed = self.t_s - this.start_s.unwrap_or(0.0);
        let remaining = this.curve.duration_s() - elapsed;
        if elapsed < this.curve.decel_start_s() || remaining > next.curve.accel_end_s() {
            return;
        }
        // The blended state at the turn's mid point, relative to the waypoint.
        let [s1, v1, a1] = this.curve.at(elapsed + 0.5 * remaining);
        let [s2, v2, a2] = next.curve.at(0.5 * remaining);
        let blend = |x1: f64, x2: f64| {
            let n = this.dir[0] * x1 + next.dir[0] * x2;
            let e = this.dir[1] * x1 + next.dir[1] * x2;
            n.hypot(e)
        };
        let pos = blend(s1 - this.curve.length_m(), s2);
        let vel = blend(v1, v2);
        let accel = blend(a1, a2);
        let speed_limit = self.params.speed_m_s;
        if pos < self.params.radius_m && vel < speed_limit && accel < self.params.corner_accel_m_s2
        {
            self.legs[k + 1].start_s = Some(self.t_s);
        }
    }

    /// Whether leg `k` is done: its profile ended, or the next leg has run for as long as
    /// this one had left when it started (half-way through the turn).
    pub fn leg_done(&self, k: usize) -> bool {
        let Some(t0) = self.legs.get(k).and_then(|l| l.start_s) else {
            return false;
        };
        let end = t0 + self.legs[k].curve.duration_s();
        match self.legs.get(k + 1).and_then(|l| l.start_s) {
            Some(t1) => self.t_s - t1 >= end - self.t_s,
            None => self.t_s >= end,
        }
    }

    /// Track time left until leg `k`'s profile ends (its whole duration if not started).
    pub fn remaining_s(&self, k: usize) -> f64 {
        let Some(leg) = self.legs.get(k) else {
            return 0.0;
        };
        match leg.start_s {
            Some(t0) => (t0 + leg.curve.duration_s() - self.t_s).max(0.0),
            None => leg.curve.duration_s(),
        }
    }

    pub fn len(&self) -> usize {
        self.legs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.legs.is_empty()
    }
}

/// Body-frame set-point (forward, right, yaw rate) for the vehicle at `pos`, heading
/// `heading_rad`, to follow `target`: the target's velocity plus PSC_POSXY_P times the
/// position error, at most WPNAV_SPEED, turned into the heading frame; the nose turns
/// toward the target's direction of travel (held below 5 % of WPNAV_SPEED, as
/// AC_PosControl does), with the turn's own rate fed forward.
pub fn follow(
    p: &WpnavParams,
    target: &Target,
    pos: [f64; 2],
    heading_rad: f64,
) -> (f64, f64, f64) {
    let mut vn = target.vel[0] + p.pos_p_1_s * (target.pos[0] - pos[0]);
    let mut ve = target.vel[1] + p.pos_p_1_s * (target.pos[1] - pos[1]);
    let speed = vn.hypot(ve);
    if speed > p.speed_m_s {
        vn *= p.speed_m_s / speed;
        ve *= p.speed_m_s / speed;
    }
    let (u, v) = heading_frame_from_ned(heading_rad, vn, ve);
    let [tvn, tve] = target.vel;
    let tspeed2 = tvn * tvn + tve * tve;
    let r = if tspeed2.sqrt() > 0.05 * p.speed_m_s {
        let course = tve.atan2(tvn);
        let course_rate = (tvn * target.accel[1] - tve * target.accel[0]) / tspeed2;
        course_rate + YAW_GAIN * wrap_pi(course - heading_rad)
    } else {
        0.0
    };
    (u, v, r.clamp(-p.yaw_rate_rad_s, p.yaw_rate_rad_s))
}

#[cfg(test)]
mod tests;
