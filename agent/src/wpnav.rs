//! `--policy wpnav`: an ArduPilot-like waypoint-navigation baseline, so that the table
//! policies are compared with what an ArduCopter user would fly on the same vehicle
//! (issue 11). Built from ArduPilot's documented parameters (AC_WPNav: WPNAV_SPEED,
//! WPNAV_ACCEL, WPNAV_RADIUS; yaw to the next waypoint, WP_YAW_BEHAVIOR = 2, at
//! ATC_RATE_Y_MAX), not from its S-curve code: straight at the waypoint at up to
//! WPNAV_SPEED, with the speed that lets it slow down at WPNAV_ACCEL to a corner speed
//! at the waypoint (to a stop at the last one), an intermediate waypoint done within
//! WPNAV_RADIUS (ArduPilot too moves on to the next segment there, whatever the
//! mission's acceptance radius), the last reached in hover inside its radius.

/// The baseline's parameters, ArduCopter's defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WpnavParams {
    /// WPNAV_SPEED, m/s (ArduCopter: 1000 cm/s).
    pub speed_m_s: f64,
    /// WPNAV_ACCEL, m/s^2 (ArduCopter 4.x: 250 cm/s^2).
    pub accel_m_s2: f64,
    /// WPNAV_RADIUS, m (ArduCopter: 200 cm).
    pub radius_m: f64,
    /// Yaw-rate limit, rad/s (our ATC_RATE_Y_MAX, 90 deg/s).
    pub yaw_rate_rad_s: f64,
}

impl Default for WpnavParams {
    fn default() -> Self {
        WpnavParams {
            speed_m_s: 10.0,
            accel_m_s2: 2.5,
            radius_m: 2.0,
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

/// Heading gain toward the waypoint, 1/s.
const YAW_GAIN: f64 = 2.0;

/// Speed to arrive at the waypoint with: a stop at the last one, else the speed at which a
/// turn of `turn_rad` fits the corner radius at WPNAV_ACCEL (v^2 (1 - cos turn) = a R).
pub fn corner_speed_m_s(p: &WpnavParams, turn_rad: Option<f64>) -> f64 {
    match turn_rad {
        None => 0.0,
        Some(t) => {
            let bend = (1.0 - t.cos()).max(0.05);
            (p.accel_m_s2 * p.radius_m / bend).sqrt().min(p.speed_m_s)
        }
    }
}

/// Body-frame set-point (forward, right, yaw rate) toward a waypoint at distance `d_m`
/// and relative bearing `b_rad`, arriving at `arrive_m_s`; sideways speed limited to
/// `v_side_max_m_s` (the vehicle flies nose first).
pub fn setpoint(
    p: &WpnavParams,
    d_m: f64,
    b_rad: f64,
    arrive_m_s: f64,
    v_side_max_m_s: f64,
) -> (f64, f64, f64) {
    let stop_m = if arrive_m_s > 0.0 { p.radius_m } else { 0.0 };
    let speed = (arrive_m_s * arrive_m_s + 2.0 * p.accel_m_s2 * (d_m - stop_m).max(0.0))
        .sqrt()
        .min(p.speed_m_s);
    // Near the last waypoint: slow down to stop on it rather than circle it.
    let speed = if arrive_m_s == 0.0 {
        speed.min(d_m)
    } else {
        speed
    };
    let u = speed * b_rad.cos();
    let v = (speed * b_rad.sin()).clamp(-v_side_max_m_s, v_side_max_m_s);
    let r = if d_m < 1.0 {
        0.0
    } else {
        (YAW_GAIN * b_rad).clamp(-p.yaw_rate_rad_s, p.yaw_rate_rad_s)
    };
    (u, v, r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slows_to_the_corner_and_stops_at_the_last() {
        let p = WpnavParams::default();
        // A 90 degree corner: v^2 = a R = 5.
        assert!(
            (corner_speed_m_s(&p, Some(std::f64::consts::FRAC_PI_2)) - 5f64.sqrt()).abs() < 1e-9
        );
        assert_eq!(corner_speed_m_s(&p, Some(0.0)), p.speed_m_s);
        // Far away: WPNAV_SPEED; at the last waypoint: nothing.
        assert_eq!(setpoint(&p, 100.0, 0.0, 0.0, 1.0).0, p.speed_m_s);
        assert_eq!(setpoint(&p, 0.0, 0.0, 0.0, 1.0).0, 0.0);
        // 5 m before a stop: sqrt(2 a d) = 5 m/s, but never more than the distance.
        assert!((setpoint(&p, 5.0, 0.0, 0.0, 1.0).0 - 5.0).abs() < 1e-9);
        // Goal abeam: turns toward it at the rate limit, sideways speed limited.
        let (_, v, r) = setpoint(&p, 20.0, std::f64::consts::FRAC_PI_2, 0.0, 1.0);
        assert_eq!((v, r), (1.0, p.yaw_rate_rad_s));
    }
}
