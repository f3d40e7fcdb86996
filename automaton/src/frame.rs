//! Frame conventions, stated once for the whole project.
//!
//! * World frame: flat-earth **NED** (x north, y east, z down), metres.
//! * Body frame: **FRD** (x forward, y right, z down). In the plane only x and y matter.
//! * Heading `psi`: angle from north to the body x axis, **positive clockwise** seen
//!   from above (a right turn has yaw rate r > 0). Heading 0 = north.
//! * Relative bearing of the goal `b`: angle from the body x axis to the line of
//!   sight to the goal, positive clockwise (goal on the right is b > 0), wrapped to
//!   [-pi, pi).
//!
//! A body-frame displacement `(dx, dy)` made from heading `psi` moves the vehicle by
//! `north = dx cos psi - dy sin psi`, `east = dx sin psi + dy cos psi`.

use std::f64::consts::PI;

/// WGS-84 equatorial radius, m: the sphere of the flat-earth conversions below.
pub const EARTH_RADIUS_M: f64 = 6_378_137.0;

/// Flat-earth (local tangent plane at `origin`, lat/lon deg) NED offset of a point, m:
/// what ArduPilot's `Location::get_distance_NE` does at mission scales (errors of a few
/// millimetres over a kilometre). One implementation for the agent and the simulator.
pub fn ned_from_geo(origin: (f64, f64), lat_deg: f64, lon_deg: f64) -> (f64, f64) {
    let n = (lat_deg - origin.0).to_radians() * EARTH_RADIUS_M;
    let e = (lon_deg - origin.1).to_radians() * EARTH_RADIUS_M * origin.0.to_radians().cos();
    (n, e)
}

/// The inverse of [`ned_from_geo`]: latitude and longitude, deg, of an NED offset.
pub fn geo_from_ned(origin: (f64, f64), north_m: f64, east_m: f64) -> (f64, f64) {
    let lat = origin.0 + (north_m / EARTH_RADIUS_M).to_degrees();
    let lon = origin.1 + (east_m / (EARTH_RADIUS_M * origin.0.to_radians().cos())).to_degrees();
    (lat, lon)
}

/// Wraps an angle in radians to [-pi, pi).
pub fn wrap_pi(angle_rad: f64) -> f64 {
    let a = (angle_rad + PI).rem_euclid(2.0 * PI) - PI;
    if a >= PI {
        a - 2.0 * PI
    } else {
        a
    }
}

/// Wraps an angle in degrees to [-180, 180).
pub fn wrap_180(angle_deg: f64) -> f64 {
    wrap_pi(angle_deg.to_radians()).to_degrees()
}

/// A horizontal vector (forward, right) in the heading frame rotated into the world's
/// (north, east), for a heading clockwise from north.
#[inline]
pub fn ned_from_heading_frame(heading_rad: f64, fwd: f64, right: f64) -> (f64, f64) {
    let (s, c) = heading_rad.sin_cos();
    (fwd * c - right * s, fwd * s + right * c)
}

/// A horizontal world vector (north, east) in the heading frame (forward, right): the
/// inverse of [`ned_from_heading_frame`].
#[inline]
pub fn heading_frame_from_ned(heading_rad: f64, north: f64, east: f64) -> (f64, f64) {
    let (s, c) = heading_rad.sin_cos();
    (c * north + s * east, -s * north + c * east)
}

/// The frame a library's trims are flown in: which heading the trims' (u, v, r) are
/// measured from and the set-points are sent in.
///
/// * `Body` (the paper's velocity control system): u, v along the body axes, r the yaw
///   rate of the nose; set-points go out as body-frame velocity and yaw rate.
/// * `Course`: u, v along a *course heading* that the agent integrates from the
///   commanded r ([`CourseHeading`]); set-points go out as NED velocity with that heading
///   as the yaw target. The translational response is then the autopilot's velocity
///   loop alone, not limited by its yaw slew (ArduPilot GUIDED: ATC_SLEW_YAW, 60 deg/s by
///   default), and the nose follows the course as fast as the autopilot turns it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CommandFrame {
    #[default]
    Body,
    Course,
}

impl CommandFrame {
    pub fn is_body(&self) -> bool {
        *self == CommandFrame::Body
    }
}

impl std::fmt::Display for CommandFrame {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            CommandFrame::Body => "body",
            CommandFrame::Course => "course",
        })
    }
}

impl std::str::FromStr for CommandFrame {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "body" => Ok(CommandFrame::Body),
            "course" => Ok(CommandFrame::Course),
            _ => Err(format!("unknown command frame `{s}` (body or course)")),
        }
    }
}

/// The course heading of [`CommandFrame::Course`]: psi_c, clockwise from north, advanced
/// by the last commanded rate over vehicle time, psi_c(t) = psi_c(t0) + r_cmd (t - t0).
/// Starts at the vehicle's yaw; unwrapped (it is a state of the agent, not a measurement).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CourseHeading {
    psi_rad: f64,
    r_rad_s: f64,
    t_s: f64,
}

impl CourseHeading {
    pub fn new(psi_rad: f64, t_s: f64) -> Self {
        CourseHeading {
            psi_rad,
            r_rad_s: 0.0,
            t_s,
        }
    }

    /// The course heading at vehicle time `t_s` (a time before the last one holds it).
    pub fn at(&mut self, t_s: f64) -> f64 {
        if t_s > self.t_s {
            self.psi_rad += self.r_rad_s * (t_s - self.t_s);
            self.t_s = t_s;
        }
        self.psi_rad
    }

    /// The course steps by `step_rad` at vehicle time `t_s` (a maneuver with a course
    /// step starts); the commanded rate goes on.
    pub fn step(&mut self, t_s: f64, step_rad: f64) {
        self.psi_rad = self.at(t_s) + step_rad;
    }

    /// The commanded course rate from now on, rad/s.
    pub fn command(&mut self, r_rad_s: f64) {
        self.r_rad_s = if r_rad_s.is_finite() { r_rad_s } else { 0.0 };
    }

    /// The commanded course rate, rad/s.
    pub fn rate(&self) -> f64 {
        self.r_rad_s
    }
}

/// A planar pose in the world frame: NED position and heading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub north_m: f64,
    pub east_m: f64,
    pub heading_rad: f64,
}

impl Pose {
    pub fn new(north_m: f64, east_m: f64, heading_rad: f64) -> Self {
        Pose {
            north_m,
            east_m,
            heading_rad,
        }
    }

    /// Applies a rigid body-frame displacement (Eqs. 1-6: the displacement is expressed
    /// in the body frame at its start and rotated into the world).
    pub fn apply(&self, m: &Motion) -> Pose {
        let (s, c) = self.heading_rad.sin_cos();
        Pose {
            north_m: self.north_m + m.dx_m * c - m.dy_m * s,
            east_m: self.east_m + m.dx_m * s + m.dy_m * c,
            heading_rad: wrap_pi(self.heading_rad + m.dpsi_rad),
        }
    }

    /// Distance to a goal and its bearing relative to the heading.
    pub fn relative_goal(&self, goal_north_m: f64, goal_east_m: f64) -> (f64, f64) {
        let dn = goal_north_m - self.north_m;
        let de = goal_east_m - self.east_m;
        let d = dn.hypot(de);
        let b = if d > 0.0 {
            wrap_pi(de.atan2(dn) - self.heading_rad)
        } else {
            0.0
        };
        (d, b)
    }
}

/// A rigid planar displacement expressed in the body frame at its start.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Motion {
    pub dx_m: f64,
    pub dy_m: f64,
    pub dpsi_rad: f64,
}

/// Coasting in a trim for `tau_s` (Eqs. 1-3 and 8-10): constant body velocity (u, v)
/// and yaw rate r, integrated exactly (a circular arc when r != 0).
///
/// x(tau) = [u sin(r tau) - v (1 - cos(r tau))] / r,
/// y(tau) = [u (1 - cos(r tau)) + v sin(r tau)] / r, psi(tau) = r tau;
/// the r -> 0 limit (x = u tau, y = v tau) is taken by series below |r tau| < 1e-4.
pub fn coast(u_m_s: f64, v_m_s: f64, r_rad_s: f64, tau_s: f64) -> Motion {
    let th = r_rad_s * tau_s;
    let (sinc, cosc) = if th.abs() < 1e-4 {
        // sin(th)/th and (1 - cos th)/th to O(th^3).
        (1.0 - th * th / 6.0, th / 2.0 - th * th * th / 24.0)
    } else {
        (th.sin() / th, (1.0 - th.cos()) / th)
    };
    let s = tau_s * sinc;
    let c = tau_s * cosc;
    Motion {
        dx_m: u_m_s * s - v_m_s * c,
        dy_m: u_m_s * c + v_m_s * s,
        dpsi_rad: th,
    }
}

/// The closest the vehicle ever comes to a goal at body coordinates (gx, gy), m, coasting
/// from the origin for any tau >= 0 in the trim (u, v, r) of [`coast`]: on its line when
/// r = 0 (the start itself if the goal is behind), on its circle (centre (-v/r, u/r),
/// radius |(u, v)| / |r|) otherwise. The solver's coast scans stop when even this
/// distance cannot beat the best action so far.
pub fn closest_approach_m(gx: f64, gy: f64, u_m_s: f64, v_m_s: f64, r_rad_s: f64) -> f64 {
    let speed = u_m_s.hypot(v_m_s);
    if r_rad_s.abs() < 1e-9 {
        let along = gx * u_m_s + gy * v_m_s;
        if along <= 0.0 || speed == 0.0 {
            gx.hypot(gy)
        } else {
            (gx * v_m_s - gy * u_m_s).abs() / speed
        }
    } else {
        let (cx, cy) = (-v_m_s / r_rad_s, u_m_s / r_rad_s);
        ((gx - cx).hypot(gy - cy) - speed / r_rad_s.abs()).abs()
    }
}

/// Where the goal is after the vehicle made the body-frame motion `m`: the goal at
/// body coordinates `(gx, gy)` before, returned in the body frame after the motion.
#[inline]
pub fn goal_after(gx: f32, gy: f32, m: &RigidF32) -> (f32, f32) {
    let px = gx - m.dx;
    let py = gy - m.dy;
    (m.cos * px + m.sin * py, -m.sin * px + m.cos * py)
}

/// A body-frame motion prepared for the hot loops: displacement and the cosine and
/// sine of the heading change, in f32.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RigidF32 {
    pub dx: f32,
    pub dy: f32,
    pub cos: f32,
    pub sin: f32,
}

impl From<Motion> for RigidF32 {
    fn from(m: Motion) -> Self {
        let (s, c) = m.dpsi_rad.sin_cos();
        RigidF32 {
            dx: m.dx_m as f32,
            dy: m.dy_m as f32,
            cos: c as f32,
            sin: s as f32,
        }
    }
}

/// atan2 with a maximal error of about 1e-5 rad (Abramowitz & Stegun 4.4.49, the
/// degree-9 odd polynomial for atan on [-1, 1], extended by octant symmetry). Used in
/// the solver's inner loop, where the bearing grid step is ~0.09 rad; the error is
/// four orders of magnitude below it. Odd in y, so mirrored inputs give mirrored output.
#[inline]
pub fn fast_atan2(y: f32, x: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, PI};
    let ax = x.abs();
    let ay = y.abs();
    if ax == 0.0 && ay == 0.0 {
        return 0.0;
    }
    let (num, den, swap) = if ay > ax {
        (ax, ay, true)
    } else {
        (ay, ax, false)
    };
    let t = num / den;
    let t2 = t * t;
    let mut a = t
        * (0.999_866
            + t2 * (-0.330_299_5 + t2 * (0.180_141 + t2 * (-0.085_133 + t2 * 0.020_835_1))));
    if swap {
        a = FRAC_PI_2 - a;
    }
    if x < 0.0 {
        a = PI - a;
    }
    if y < 0.0 {
        -a
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_coast_sample_comes_closer_than_the_closest_approach() {
        // Straight, turning and turning-on-the-spot trims, goals all around: sampled
        // coasts never beat the bound, and come within a few mm of it.
        for &(u, v, r) in &[
            (5.0, 0.0, 0.0),
            (2.0, -0.3, 0.0),
            (3.0, 0.2, 0.66),
            (1.0, 0.0, -1.0),
            (0.0, 0.0, 1.0),
        ] {
            for k in 0..36 {
                let b = f64::from(k) * 10f64.to_radians();
                let (gx, gy) = (12.0 * b.cos(), 12.0 * b.sin());
                let bound = closest_approach_m(gx, gy, u, v, r);
                let closest = (0..40_000)
                    .map(|i| {
                        let m = coast(u, v, r, f64::from(i) * 1e-3);
                        (gx - m.dx_m).hypot(gy - m.dy_m)
                    })
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    closest >= bound - 1e-9,
                    "{u} {v} {r} {k}: {closest} < {bound}"
                );
                assert!(
                    closest - bound < 5e-3,
                    "{u} {v} {r} {k}: {closest} vs {bound}"
                );
            }
        }
    }

    #[test]
    fn heading_frame_and_ned_rotations_are_inverse() {
        // Heading east: forward is east, right is south.
        let (n, e) = ned_from_heading_frame(std::f64::consts::FRAC_PI_2, 2.0, 1.0);
        assert!((n + 1.0).abs() < 1e-12 && (e - 2.0).abs() < 1e-12);
        let (f, r) = heading_frame_from_ned(0.7, n, e);
        let (n2, e2) = ned_from_heading_frame(0.7, f, r);
        assert!((n2 - n).abs() < 1e-12 && (e2 - e).abs() < 1e-12);
    }

    #[test]
    fn geo_round_trip_and_scale() {
        let home = (-35.363262, 149.165237);
        let (lat, lon) = geo_from_ned(home, 30.0, -18.5);
        let (n, e) = ned_from_geo(home, lat, lon);
        assert!((n - 30.0).abs() < 1e-6 && (e + 18.5).abs() < 1e-6);
        // 1e-4 deg of latitude is 11.13 m.
        let (n, _) = ned_from_geo(home, home.0 + 1e-4, home.1);
        assert!((n - 11.132).abs() < 1e-3, "{n}");
    }

    #[test]
    fn coast_straight_and_arc() {
        let m = coast(3.0, 0.0, 0.0, 2.0);
        assert!((m.dx_m - 6.0).abs() < 1e-12 && m.dy_m.abs() < 1e-12);
        // Quarter circle to the right at 1 m/s, 0.5 rad/s: radius 2 m.
        let q = std::f64::consts::FRAC_PI_2 / 0.5;
        let m = coast(1.0, 0.0, 0.5, q);
        assert!((m.dx_m - 2.0).abs() < 1e-9, "{m:?}");
        assert!((m.dy_m - 2.0).abs() < 1e-9, "{m:?}");
        // Series and closed form agree across the switch (r differs by 2e-9 rad/s,
        // which alone moves y by u tau^2 / 2 * 2e-9 = 2e-9 m).
        let a = coast(2.0, 0.3, 1e-4 - 1e-9, 1.0);
        let b = coast(2.0, 0.3, 1e-4 + 1e-9, 1.0);
        assert!(
            (a.dx_m - b.dx_m).abs() < 1e-8 && (a.dy_m - b.dy_m).abs() < 1e-8,
            "{a:?} {b:?}"
        );
    }

    #[test]
    fn pose_apply_rotates_body_into_ned() {
        // Heading east (90 deg): forward motion goes east, right goes south.
        let p = Pose::new(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let q = p.apply(&Motion {
            dx_m: 1.0,
            dy_m: 2.0,
            dpsi_rad: 0.0,
        });
        assert!((q.east_m - 1.0).abs() < 1e-12 && (q.north_m + 2.0).abs() < 1e-12);
        let (d, b) = Pose::new(0.0, 0.0, 0.0).relative_goal(5.1, 24.9);
        assert!((d - 25.417).abs() < 1e-3);
        assert!((b.to_degrees() - 78.42).abs() < 0.01);
    }

    #[test]
    fn fast_atan2_error_bound() {
        let mut worst = 0.0f64;
        for i in 0..3600 {
            let a = (i as f64 / 10.0).to_radians() - std::f64::consts::PI;
            for r in [1e-3f64, 1.0, 50.0] {
                let (y, x) = ((r * a.sin()) as f32, (r * a.cos()) as f32);
                let e = wrap_pi(fast_atan2(y, x) as f64 - (y as f64).atan2(x as f64)).abs();
                worst = worst.max(e);
            }
        }
        assert!(worst < 2e-5, "worst {worst}");
        assert_eq!(fast_atan2(-0.3, 0.7), -fast_atan2(0.3, 0.7));
    }

    #[test]
    fn wrap_is_half_open() {
        assert_eq!(wrap_180(180.0), -180.0);
        assert!((wrap_180(-190.0) - 170.0).abs() < 1e-9);
    }
}
