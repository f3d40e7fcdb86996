//! The capture that cannot orbit (issue 24). A table valued for one vehicle can, on
//! another, cycle for ever in the last metre: on ArduPilot's SITL the envelope library's
//! policy circled its last waypoint 1.3-1.8 m away for 290 s, alternating a forward and a
//! turning maneuver, and circled a pass-through waypoint 1.7-2.2 m away in a 2 m/s turn.
//! So the watch measures progress near every waypoint: inside [`CAPTURE_NEAR_M`], the
//! distance must shrink by [`CAPTURE_PROGRESS_M`] at least every [`CAPTURE_NO_PROGRESS_S`].
//! If it does not, the guidance gives the waypoint to the autopilot's own position
//! controller (a GUIDED position set-point at the waypoint, which ArduPilot flies with its
//! own acceleration and jerk limits): a pass-through waypoint is reached on entering its
//! radius, one that ends in hover once the vehicle is inside the radius and settled.
//! Entering the radius counts as progress: a stop that overshoots through the centre at
//! speed leaves a best distance the way back cannot beat, and on the SITL the fallback then
//! took a vehicle already back inside the circle and closing at 0.4 m/s (its position
//! controller then pushed to 0.5 m/s and settled 1.5 s later).
//!
//! Small progress alone can still circle: on the SITL (random-9-12, stop 52) a vehicle
//! stayed 1.03-1.37 m from a waypoint at 1 m/s for 6.8 s, each 0.1 m gained restarting the
//! 3 s. So the time spent just outside the radius, within [`CAPTURE_DWELL_BAND_M`] of its
//! edge, is also bounded, by [`CAPTURE_DWELL_S`] from the last entry into the radius. Over
//! 2571 waypoint legs of 568 SITL flights (stops 48-52) only that one spent more than 4 s
//! within 1 m outside a 1 m radius; the next longest, 3.90 s, were all captured anyway.

/// Distance from the waypoint inside which progress is watched, m.
pub const CAPTURE_NEAR_M: f64 = 3.0;
/// Longest time without progress near the waypoint before the fallback, s.
pub const CAPTURE_NO_PROGRESS_S: f64 = 3.0;
/// What counts as progress: the distance shrinking below the best so far by this, m.
pub const CAPTURE_PROGRESS_M: f64 = 0.1;
/// The band just outside the radius where time is bounded whatever the progress, m.
pub const CAPTURE_DWELL_BAND_M: f64 = 1.0;
/// Longest time in that band (counted from the last entry into the radius), s.
pub const CAPTURE_DWELL_S: f64 = 4.0;
/// Under the fallback, the waypoint is reached inside its radius below this speed, m/s.
pub const CAPTURE_SETTLED_M_S: f64 = 0.3;
/// The in-process stand-in for the autopilot's position loop (the evaluation's vehicles,
/// which take velocity only): gain, 1/s, and speed limit, m/s. The simulator's own GUIDED
/// position hold uses 0.25 1/s; a capture from under 3 m wants a quicker one.
pub const CAPTURE_KP_1_S: f64 = 0.8;
pub const CAPTURE_MAX_M_S: f64 = 1.5;

/// Progress near one waypoint.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CaptureWatch {
    /// The best distance inside [`CAPTURE_NEAR_M`] so far and when it was reached.
    best: Option<(f64, f64)>,
    /// Inside the waypoint's radius at the last update.
    inside: bool,
    /// Vehicle time of the last update, s.
    last_t_s: Option<f64>,
    /// Time in the dwell band since the last entry into the radius, s.
    dwell_s: f64,
    fallen_back: bool,
}

impl CaptureWatch {
    /// Feeds the distance at vehicle time `t_s` to a waypoint of radius `radius_m`; true on
    /// the step the fallback starts.
    pub fn update(&mut self, t_s: f64, distance_m: f64, radius_m: f64) -> bool {
        let entered = distance_m <= radius_m && !self.inside;
        self.inside = distance_m <= radius_m;
        // A gap in the estimates (a pause, a link loss) counts as at most 1 s of dwell.
        let dt_s = self.last_t_s.map_or(0.0, |t| (t_s - t).clamp(0.0, 1.0));
        self.last_t_s = Some(t_s);
        if self.fallen_back || distance_m > CAPTURE_NEAR_M {
            return false;
        }
        if entered {
            self.best = Some((distance_m, t_s));
            self.dwell_s = 0.0;
            return false;
        }
        let band_m = (radius_m + CAPTURE_DWELL_BAND_M).min(CAPTURE_NEAR_M);
        if distance_m > radius_m && distance_m <= band_m {
            self.dwell_s += dt_s;
            if self.dwell_s > CAPTURE_DWELL_S {
                self.fallen_back = true;
                return true;
            }
        }
        match self.best {
            Some((d, _)) if distance_m < d - CAPTURE_PROGRESS_M => {
                self.best = Some((distance_m, t_s));
            }
            Some((_, since)) if t_s - since > CAPTURE_NO_PROGRESS_S => {
                self.fallen_back = true;
                return true;
            }
            Some(_) => {}
            None => self.best = Some((distance_m, t_s)),
        }
        false
    }

    /// Whether the autopilot's position controller has the waypoint.
    pub fn fallen_back(&self) -> bool {
        self.fallen_back
    }
}

/// The body-frame velocity (forward, right), m/s, the in-process stand-in commands toward
/// a waypoint `(dn, de)` metres away (north, east) at `heading_rad`.
pub fn stand_in_velocity(dn_m: f64, de_m: f64, heading_rad: f64) -> (f64, f64) {
    let (mut vn, mut ve) = (CAPTURE_KP_1_S * dn_m, CAPTURE_KP_1_S * de_m);
    let speed = vn.hypot(ve);
    if speed > CAPTURE_MAX_M_S {
        vn *= CAPTURE_MAX_M_S / speed;
        ve *= CAPTURE_MAX_M_S / speed;
    }
    automaton::frame::heading_frame_from_ned(heading_rad, vn, ve)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circling_at_constant_distance_falls_back_after_the_window_and_closing_in_does_not() {
        // An orbit 1.3-1.8 m away (what ArduPilot's SITL flew): fallback 3 s after the
        // last progress (the closest pass, at 2.4 s).
        let mut w = CaptureWatch::default();
        let mut started = None;
        for k in 0..200 {
            let t = k as f64 * 0.05;
            let d = 1.55 + 0.25 * (t * 2.0).sin();
            if w.update(t, d, 1.0) {
                started = Some(t);
                break;
            }
        }
        let t = started.expect("an orbit must fall back");
        assert!((3.0..6.0).contains(&t), "fell back at {t} s");
        // A steady approach at 0.5 m/s from 3 m never does.
        let mut w = CaptureWatch::default();
        for k in 0..120 {
            let t = k as f64 * 0.05;
            assert!(
                !w.update(t, (3.0 - 0.5 * t).max(0.2), 1.0) || t > 5.5,
                "fell back at {t} s on an approach"
            );
        }
        // Far away, nothing is watched.
        let mut w = CaptureWatch::default();
        assert!((0..400).all(|k| !w.update(k as f64 * 0.05, 10.0, 1.0)));
        assert!(!w.fallen_back());
    }

    #[test]
    fn coming_back_into_the_radius_after_an_overshoot_is_progress() {
        // Through the centre at 2.3 m/s (0.31 m at its closest), out to 1.32 m, back in
        // at 0.4 m/s (the SITL's random-8-3): back inside at 1.8 s, 0.2 m out from 3.8 s.
        let d = |t: f64| {
            if t < 1.0 {
                0.31 + t
            } else {
                (1.31 - 0.4 * (t - 1.0)).max(0.2)
            }
        };
        let mut w = CaptureWatch::default();
        for k in 0..=108 {
            let t = k as f64 * 0.05;
            assert!(
                !w.update(t, d(t), 1.0),
                "fell back at {t} s, {} m out",
                d(t)
            );
        }
        // Staying outside the radius after the overshoot is no progress.
        let mut w = CaptureWatch::default();
        let fell =
            (0..=120).find(|&k| w.update(k as f64 * 0.05, d((k as f64 * 0.05).min(1.5)), 1.0));
        assert!(fell.is_some());
    }

    #[test]
    fn creeping_in_just_outside_the_radius_falls_back_after_the_dwell() {
        // random-9-12 on the SITL: 1.37 m out, 0.1 m closer every 2.5 s (each a progress
        // that restarted the 3 s): the dwell ends it after 4 s.
        let mut w = CaptureWatch::default();
        let fell = (0..400).find(|&k| {
            let t = k as f64 * 0.05;
            w.update(t, 1.37 - 0.041 * t, 1.0)
        });
        let t = fell.expect("a creep must fall back") as f64 * 0.05;
        assert!((4.0..4.2).contains(&t), "fell back at {t} s");
        // Crossing the band into the radius at 0.3 m/s (3.3 s in it) does not.
        let mut w = CaptureWatch::default();
        assert!((0..100).all(|k| {
            let t = k as f64 * 0.05;
            !w.update(t, (2.0 - 0.3 * t).max(0.5), 1.0)
        }));
    }

    #[test]
    fn the_stand_in_flies_toward_the_waypoint_no_faster_than_its_limit() {
        // Waypoint 2 m east, heading north: to the right.
        let (u, v) = stand_in_velocity(0.0, 2.0, 0.0);
        assert!(u.abs() < 1e-9 && (v - 1.5).abs() < 1e-9, "{u} {v}");
        let (u, v) = stand_in_velocity(0.5, 0.0, std::f64::consts::PI);
        assert!((u + 0.4).abs() < 1e-9 && v.abs() < 1e-9, "{u} {v}");
    }
}
