//! The agent's own velocity shaping (`Meta::command_shaping`): every change of the
//! commanded NED velocity (a maneuver's step, a course step, a turn's rotation) is turned
//! into a jerk- and acceleration-limited path, sent as velocity with its acceleration.
//!
//! Why: ArduCopter's GUIDED shapes a velocity step itself with WPNAV_ACCEL (2.5 m/s^2 on
//! the trad-heli SITL) and PSC_JERK_XY (5 m/s^3), and approaches the end along a 0.5 s
//! exponential (`AC_PosControl::input_vel_accel_NE_m` -> `shape_vel_accel_xy`, its
//! `sqrt_controller` gain jerk / accel). With the acceleration fields set it holds only its
//! own correction to WPNAV_ACCEL and adds the given acceleration on top, the lean angle
//! (ANGLE_MAX 30 deg, 5.7 m/s^2) limiting the sum (`ModeGuided::set_velaccel`,
//! `limit_output = false`). A path shaped here within PSC_JERK_XY is then flown as sent, at
//! the acceleration chosen here. The same law as ArduPilot's, with its own limits and a
//! faster end: [`sqrt_correction`] at [`END_GAIN_PER_S`].
//!
//! Frames: NED (north, east), m/s and m/s^2; vehicle time, s.

use automaton::library::Shaping;

/// Gain of the shaped velocity's approach to its target once the error is small, 1/s:
/// within 0.3 m/s after 0.6 s of a 1 m/s step, against ArduPilot's 0.75 s at its
/// jerk / accel = 2 /s.
pub const END_GAIN_PER_S: f64 = 4.0;

/// Longest step between two set-points the shaper integrates over, s. A longer gap (a
/// stalled link, a position target in between) starts again from the measured velocity.
pub const MAX_STEP_S: f64 = 0.25;

/// ArduPilot's `sqrt_controller` (AP_Math/control.cpp), one axis: the correction that
/// closes `error` (> 0) with gain `p` near zero and, beyond the linear range
/// `limit / p^2`, along the curve on which a rate limited to `limit` closes it exactly
/// (sqrt(2 limit (error - range / 2))); never more than closes it within `dt`.
pub fn sqrt_correction(error: f64, p: f64, limit: f64, dt_s: f64) -> f64 {
    let linear = limit / (p * p);
    let c = if error > linear {
        (2.0 * limit * (error - linear / 2.0)).sqrt()
    } else {
        p * error
    };
    if dt_s > 0.0 {
        c.min(error / dt_s)
    } else {
        c
    }
}

/// `v` scaled down to length `max` if longer.
fn clamp_len([x, y]: [f64; 2], max: f64) -> [f64; 2] {
    let n = x.hypot(y);
    if n > max && n > 0.0 {
        [x * max / n, y * max / n]
    } else {
        [x, y]
    }
}

/// The shaped velocity command and its acceleration.
#[derive(Clone, Debug)]
pub struct VelocityShaper {
    limits: Shaping,
    /// (time, velocity, acceleration) of the last set-point; `None` until the first.
    state: Option<(f64, [f64; 2], [f64; 2])>,
}

impl VelocityShaper {
    pub fn new(limits: Shaping) -> Self {
        VelocityShaper {
            limits,
            state: None,
        }
    }

    /// The next set-point starts from the measured velocity again.
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// The set-point at `t_s` toward the `target` velocity, whose own acceleration is
    /// `target_accel` (a turn's r x v), from the last one; the first (or the first after
    /// [`VelocityShaper::reset`] or a gap over [`MAX_STEP_S`]) starts from `measured`.
    /// Returns (velocity, acceleration). Allocates nothing.
    pub fn step(
        &mut self,
        t_s: f64,
        target: [f64; 2],
        target_accel: [f64; 2],
        measured: [f64; 2],
    ) -> ([f64; 2], [f64; 2]) {
        let (t_s, vel, accel, dt) = match self.state {
            Some((t0, v, a)) if (0.0..=MAX_STEP_S).contains(&(t_s - t0)) => (t_s, v, a, t_s - t0),
            // Time never runs backwards: an older stamp integrates nothing.
            Some((t0, v, a)) if t_s < t0 => (t0, v, a, 0.0),
            _ => (t_s, measured, [0.0; 2], 0.0),
        };
        let Shaping {
            accel_m_s2: a_max,
            jerk_m_s3: j_max,
        } = self.limits;
        let err = [target[0] - vel[0], target[1] - vel[1]];
        let e = err[0].hypot(err[1]);
        let corr = if e > 1e-9 {
            let c = sqrt_correction(e, END_GAIN_PER_S, j_max, dt).min(a_max);
            [err[0] / e * c, err[1] / e * c]
        } else {
            [0.0; 2]
        };
        let want = clamp_len(
            [target_accel[0] + corr[0], target_accel[1] + corr[1]],
            a_max,
        );
        let da = clamp_len([want[0] - accel[0], want[1] - accel[1]], j_max * dt);
        let accel = [accel[0] + da[0], accel[1] + da[1]];
        let vel = [vel[0] + accel[0] * dt, vel[1] + accel[1] * dt];
        self.state = Some((t_s, vel, accel));
        (vel, accel)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMITS: Shaping = Shaping {
        accel_m_s2: 4.5,
        jerk_m_s3: 4.5,
    };

    /// Steps at 20 Hz toward a fixed target from rest; (time within `tol` for good,
    /// largest overshoot along the step, largest acceleration, largest jerk).
    fn run(target: [f64; 2], tol: f64) -> (f64, f64, f64, f64) {
        let mut s = VelocityShaper::new(LIMITS);
        let (mut t_in, mut over, mut a_max, mut j_max) = (f64::NAN, 0.0_f64, 0.0_f64, 0.0_f64);
        let n = target[0].hypot(target[1]);
        let mut last_a = [0.0; 2];
        s.step(0.0, target, [0.0; 2], [0.0; 2]);
        for k in 1..200 {
            let t = k as f64 * 0.05;
            let (v, a) = s.step(t, target, [0.0; 2], [9.0; 2]);
            let err = (target[0] - v[0]).hypot(target[1] - v[1]);
            over = over.max((v[0] * target[0] + v[1] * target[1]) / n - n);
            a_max = a_max.max(a[0].hypot(a[1]));
            j_max = j_max.max((a[0] - last_a[0]).hypot(a[1] - last_a[1]) / 0.05);
            last_a = a;
            if err >= tol {
                t_in = f64::NAN;
            } else if t_in.is_nan() {
                t_in = t;
            }
        }
        (t_in, over, a_max, j_max)
    }

    #[test]
    fn a_step_is_flown_within_the_limits_without_overshoot() {
        for (target, by_s) in [([1.0, 0.0], 0.7), ([0.0, 5.0], 1.9), ([-6.0, 8.0], 3.0)] {
            let (t_in, over, a, j) = run(target, 0.3);
            assert!(t_in <= by_s, "{target:?}: within 0.3 m/s after {t_in} s");
            assert!(over < 0.02, "{target:?}: overshoot {over}");
            assert!(a <= LIMITS.accel_m_s2 + 1e-9, "{target:?}: accel {a}");
            assert!(j <= LIMITS.jerk_m_s3 + 1e-9, "{target:?}: jerk {j}");
        }
    }

    #[test]
    fn faster_than_ardupilots_own_shaping_of_a_large_step() {
        // ArduPilot's (2.5 m/s^2, 5 m/s^3, gain 2 /s) takes 4.45 s to within 0.3 m/s of a
        // 10 m/s step; the shipped library measured 4.40 s (hover to 10 m/s).
        let (t_in, ..) = run([10.0, 0.0], 0.3);
        assert!(t_in < 3.0, "{t_in}");
    }

    #[test]
    fn a_steady_turn_is_tracked_with_its_own_acceleration() {
        // 5 m/s turning at 0.4 rad/s: the target rotates, its acceleration r x v.
        let mut s = VelocityShaper::new(LIMITS);
        let (r, u) = (0.4_f64, 5.0);
        let at = |t: f64| [u * (r * t).cos(), u * (r * t).sin()];
        let acc = |t: f64| [-r * u * (r * t).sin(), r * u * (r * t).cos()];
        s.step(0.0, at(0.0), acc(0.0), at(0.0));
        let (mut worst, mut last) = (0.0_f64, ([0.0; 2], [0.0; 2]));
        for k in 1..100 {
            let t = k as f64 * 0.05;
            last = s.step(t, at(t), acc(t), [0.0; 2]);
            if k > 20 {
                let v = last.0;
                worst = worst.max((v[0] - at(t)[0]).hypot(v[1] - at(t)[1]));
            }
        }
        assert!(worst < 0.1, "lags the turn by {worst} m/s");
        let a = last.1;
        assert!((a[0].hypot(a[1]) - r * u).abs() < 0.1, "acceleration {a:?}");
    }

    #[test]
    fn starts_from_the_measured_velocity_after_a_gap_or_a_reset() {
        let mut s = VelocityShaper::new(LIMITS);
        assert_eq!(s.step(1.0, [3.0, 0.0], [0.0; 2], [1.0, 1.0]).0, [1.0, 1.0]);
        let (v, _) = s.step(1.05, [3.0, 0.0], [0.0; 2], [9.0, 9.0]);
        assert!(v[0] > 1.0 && v[0] < 1.1, "{v:?}");
        // A gap over MAX_STEP_S: from the measurement again, nothing integrated.
        assert_eq!(s.step(2.0, [3.0, 0.0], [0.0; 2], [2.0, 0.0]).0, [2.0, 0.0]);
        s.reset();
        assert_eq!(s.step(2.05, [3.0, 0.0], [0.0; 2], [0.5, 0.0]).0, [0.5, 0.0]);
        // Time never runs backwards: an older stamp integrates nothing.
        let before = s.step(2.10, [3.0, 0.0], [0.0; 2], [0.0; 2]).0;
        assert_eq!(s.step(2.0, [3.0, 0.0], [0.0; 2], [0.0; 2]).0, before);
    }

    #[test]
    fn the_correction_closes_the_error_along_ardupilots_curve() {
        // Linear range limit / p^2 = 4.5 / 16.
        assert!((sqrt_correction(0.1, 4.0, 4.5, 0.0) - 0.4).abs() < 1e-12);
        let e = 2.0_f64;
        let want = (2.0 * 4.5 * (e - 4.5 / 32.0)).sqrt();
        assert!((sqrt_correction(e, 4.0, 4.5, 0.0) - want).abs() < 1e-12);
        assert_eq!(sqrt_correction(0.01, 4.0, 4.5, 0.05), 0.01 * 4.0);
        assert_eq!(sqrt_correction(2.0, 4.0, 4.5, 0.05).min(40.0), want);
    }
}
