//! Checks on what comes from the link, before anything uses it, and on what leaves it.
//!
//! Every sample the guidance reads (LOCAL_POSITION_NED, ATTITUDE, GLOBAL_POSITION_INT,
//! HOME_POSITION) is checked here: finite, in a physical range, and, for the state clock,
//! monotonic with a bounded forward jump. A bad sample is dropped and counted; the state
//! then goes stale after `fly::STALE_STATE` as with a silent vehicle. On the way out,
//! [`SetpointLimits::bound`] is the last gate of every velocity set-point: nothing
//! non-finite or outside the flight envelope leaves the agent.
//!
//! Pure and synchronous (no I/O): the link calls it on every message it absorbs.

#![allow(deprecated)]

use mavlink::dialects::ardupilotmega::*;
use std::time::Instant;

/// Positions beyond this from the EKF origin are refused, m (the agent's `--max-range`
/// defaults to 1 km; 100 km leaves room for any sane origin).
pub const MAX_POSITION_M: f32 = 100_000.0;
/// Velocities beyond this are refused, m/s (an X-Cell flies well under 40 m/s).
pub const MAX_VELOCITY_M_S: f32 = 100.0;
/// Body rates beyond this are refused, rad/s.
pub const MAX_RATE_RAD_S: f32 = 50.0;
/// Pitch at or beyond this is refused, rad: the yaw-rate estimate divides by cos(pitch).
pub const MAX_PITCH_RAD: f32 = 1.5;
/// The vehicle's clock may run this much faster than the wall clock between two samples
/// (the bundled simulator's `--speedup` is at most this), plus [`CLOCK_SLACK_MS`].
pub const MAX_CLOCK_RATE: f64 = 100.0;
pub const CLOCK_SLACK_MS: f64 = 1000.0;
/// After this many consecutive refused samples whose clock runs steadily among themselves
/// (a vehicle reboot restarts time_boot_ms), the new clock is taken.
pub const CLOCK_REBASE_SAMPLES: u32 = 20;

/// Why a sample was dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reject {
    NotFinite,
    OutOfRange,
    /// time_boot_ms went backwards or repeated.
    ClockBackwards,
    /// time_boot_ms jumped forward by more than the wall clock allows.
    ClockJump,
}

/// Counts of dropped samples, for the summary.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Rejected {
    pub not_finite: u64,
    pub out_of_range: u64,
    pub clock_backwards: u64,
    pub clock_jump: u64,
}

impl Rejected {
    pub fn count(&mut self, r: Reject) {
        match r {
            Reject::NotFinite => self.not_finite += 1,
            Reject::OutOfRange => self.out_of_range += 1,
            Reject::ClockBackwards => self.clock_backwards += 1,
            Reject::ClockJump => self.clock_jump += 1,
        }
    }
    pub fn total(&self) -> u64 {
        self.not_finite + self.out_of_range + self.clock_backwards + self.clock_jump
    }
}

fn finite_within(values: &[f32], limit: f32) -> Result<(), Reject> {
    if values.iter().any(|v| !v.is_finite()) {
        return Err(Reject::NotFinite);
    }
    if values.iter().any(|v| v.abs() > limit) {
        return Err(Reject::OutOfRange);
    }
    Ok(())
}

/// LOCAL_POSITION_NED: position and velocity finite and in range.
pub fn check_local(l: &LOCAL_POSITION_NED_DATA) -> Result<(), Reject> {
    finite_within(&[l.x, l.y, l.z], MAX_POSITION_M)?;
    finite_within(&[l.vx, l.vy, l.vz], MAX_VELOCITY_M_S)
}

/// ATTITUDE: angles finite, roll and yaw within a turn and a bit, pitch short of vertical,
/// rates in range.
pub fn check_attitude(a: &ATTITUDE_DATA) -> Result<(), Reject> {
    finite_within(&[a.roll, a.yaw], 2.0 * std::f32::consts::PI + 0.01)?;
    finite_within(&[a.pitch], MAX_PITCH_RAD)?;
    finite_within(&[a.rollspeed, a.pitchspeed, a.yawspeed], MAX_RATE_RAD_S)
}

fn lat_lon_ok(lat_e7: i32, lon_e7: i32) -> Result<(), Reject> {
    if lat_e7.unsigned_abs() > 900_000_000 || lon_e7.unsigned_abs() > 1_800_000_000 {
        return Err(Reject::OutOfRange);
    }
    Ok(())
}

pub fn check_global(g: &GLOBAL_POSITION_INT_DATA) -> Result<(), Reject> {
    lat_lon_ok(g.lat, g.lon)
}

/// HOME_POSITION: latitude and longitude on the globe; (0, 0) is ArduPilot's "not set".
pub fn check_home(h: &HOME_POSITION_DATA) -> Result<(), Reject> {
    lat_lon_ok(h.latitude, h.longitude)?;
    if h.latitude == 0 && h.longitude == 0 {
        return Err(Reject::OutOfRange);
    }
    Ok(())
}

/// The state clock (time_boot_ms of LOCAL_POSITION_NED): monotonic, and never further
/// ahead of the last accepted sample than the wall clock allows at [`MAX_CLOCK_RATE`].
/// A single wild timestamp is dropped and the next good one is accepted; a clock that
/// restarted (vehicle reboot) is taken after [`CLOCK_REBASE_SAMPLES`] steady samples.
#[derive(Clone, Debug, Default)]
pub struct Clock {
    last: Option<(u32, Instant)>,
    /// A run of refused samples consistent among themselves: (last time, wall, count).
    candidate: Option<(u32, Instant, u32)>,
}

impl Clock {
    fn steady(from: (u32, Instant), t_ms: u32, now: Instant) -> Result<(), Reject> {
        let dt_ms = t_ms as i64 - from.0 as i64;
        if dt_ms <= 0 {
            return Err(Reject::ClockBackwards);
        }
        let wall_ms = now.saturating_duration_since(from.1).as_secs_f64() * 1000.0;
        if dt_ms as f64 > CLOCK_SLACK_MS + MAX_CLOCK_RATE * wall_ms {
            return Err(Reject::ClockJump);
        }
        Ok(())
    }

    /// Accept or refuse a sample stamped `t_ms` that arrived at `now`.
    pub fn accept(&mut self, t_ms: u32, now: Instant) -> Result<(), Reject> {
        let Some(last) = self.last else {
            self.last = Some((t_ms, now));
            return Ok(());
        };
        match Self::steady(last, t_ms, now) {
            Ok(()) => {
                self.last = Some((t_ms, now));
                self.candidate = None;
                Ok(())
            }
            Err(why) => {
                let n = match self.candidate {
                    Some((c, w, n)) if Self::steady((c, w), t_ms, now).is_ok() => n + 1,
                    _ => 1,
                };
                if n >= CLOCK_REBASE_SAMPLES {
                    tracing::warn!("the vehicle's clock restarted or jumped for good: taking it");
                    self.last = Some((t_ms, now));
                    self.candidate = None;
                    return Ok(());
                }
                self.candidate = Some((t_ms, now, n));
                Err(why)
            }
        }
    }
}

/// The envelope a velocity set-point must lie in (body frame, FRD; vz down).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SetpointLimits {
    pub u_m_s: f64,
    pub v_m_s: f64,
    pub vz_m_s: f64,
    pub r_rad_s: f64,
}

impl SetpointLimits {
    /// The library's envelope with a 20 % margin (the guidance commands library trims;
    /// the pursuit baseline stays inside them), climb and descent at 1.5 m/s.
    pub fn of_library(lib: &automaton::Library) -> SetpointLimits {
        Self::of_commands(lib.trims.iter().map(|t| (t.u_cmd, t.v_cmd, t.r_cmd)))
    }

    /// The envelope of trim commands (u, v, r) with the same margins as
    /// [`SetpointLimits::of_library`] (`ma-agent characterize` flies a catalogue's).
    pub fn of_commands(commands: impl Iterator<Item = (f64, f64, f64)>) -> SetpointLimits {
        let mut most = [0.0f64; 3];
        for (u, v, r) in commands {
            most = [
                most[0].max(u.abs()),
                most[1].max(v.abs()),
                most[2].max(r.abs()),
            ];
        }
        let margin = |x: f64| x * 1.2 + 0.1;
        SetpointLimits {
            u_m_s: margin(most[0]),
            v_m_s: margin(most[1]),
            vz_m_s: 1.5,
            r_rad_s: margin(most[2]),
        }
    }

    /// These limits with the horizontal speeds at most `max_m_s` (a vehicle speed limit), if
    /// given.
    pub fn capped(mut self, max_m_s: Option<f64>) -> Self {
        if let Some(v) = max_m_s {
            self.u_m_s = self.u_m_s.min(v);
            self.v_m_s = self.v_m_s.min(v);
        }
        self
    }

    /// The set-point that may leave: any non-finite component makes it a hover (all
    /// zero, the safe command in GUIDED); finite components are clamped to the envelope.
    /// Returns the bounded set-point and whether it had to be replaced by a hover.
    pub fn bound(&self, vx: f64, vy: f64, vz: f64, yaw_rate: f64) -> ([f64; 4], bool) {
        if ![vx, vy, vz, yaw_rate].iter().all(|v| v.is_finite()) {
            return ([0.0; 4], true);
        }
        (
            [
                vx.clamp(-self.u_m_s, self.u_m_s),
                vy.clamp(-self.v_m_s, self.v_m_s),
                vz.clamp(-self.vz_m_s, self.vz_m_s),
                yaw_rate.clamp(-self.r_rad_s, self.r_rad_s),
            ],
            false,
        )
    }
}

impl Default for SetpointLimits {
    /// Conservative limits until the library's are set.
    fn default() -> Self {
        SetpointLimits {
            u_m_s: 3.0,
            v_m_s: 1.0,
            vz_m_s: 1.5,
            r_rad_s: 1.2,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    const HOSTILE: [f64; 9] = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1e30,
        -1e30,
        999.0,
        -0.0,
        1e-300,
        f64::MAX,
    ];

    #[test]
    fn no_non_finite_or_out_of_envelope_setpoint_leaves() {
        let lim = SetpointLimits::default();
        let mut n = 0;
        // black_box: without it LLVM unrolls the 9^4 constant iterations, with `bound`
        // inlined in each, and the release test build spent over 3 min in ThinLTO here.
        let hostile = std::hint::black_box(&HOSTILE);
        for &a in hostile {
            for &b in hostile {
                for &c in hostile {
                    for &d in hostile {
                        let ([vx, vy, vz, r], _) = lim.bound(a, b, c, d);
                        assert!([vx, vy, vz, r].iter().all(|v| v.is_finite()));
                        assert!(vx.abs() <= lim.u_m_s && vy.abs() <= lim.v_m_s);
                        assert!(vz.abs() <= lim.vz_m_s && r.abs() <= lim.r_rad_s);
                        n += 1;
                    }
                }
            }
        }
        assert_eq!(n, 9usize.pow(4));
        // A NaN anywhere gives a hover, not a half-kept command.
        assert_eq!(lim.bound(2.0, 0.0, f64::NAN, 0.5), ([0.0; 4], true));
        assert_eq!(lim.bound(2.0, 0.0, 0.0, 0.5), ([2.0, 0.0, 0.0, 0.5], false));
    }

    #[test]
    fn bad_samples_are_refused() {
        let good = LOCAL_POSITION_NED_DATA {
            time_boot_ms: 1,
            x: 1.0,
            y: 2.0,
            z: -10.0,
            vx: 1.0,
            vy: 0.0,
            vz: 0.0,
        };
        assert_eq!(check_local(&good), Ok(()));
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let l = LOCAL_POSITION_NED_DATA { z: bad, ..good };
            assert_eq!(check_local(&l), Err(Reject::NotFinite));
        }
        let far = LOCAL_POSITION_NED_DATA { x: 1e9, ..good };
        assert_eq!(check_local(&far), Err(Reject::OutOfRange));
        let att = ATTITUDE_DATA {
            pitch: std::f32::consts::FRAC_PI_2,
            ..Default::default()
        };
        assert_eq!(check_attitude(&att), Err(Reject::OutOfRange));
        assert_eq!(check_attitude(&ATTITUDE_DATA::default()), Ok(()));
        let home = HOME_POSITION_DATA {
            latitude: 950_000_000,
            longitude: 1,
            ..Default::default()
        };
        assert_eq!(check_home(&home), Err(Reject::OutOfRange));
    }

    #[test]
    fn one_wild_timestamp_is_dropped_and_the_flight_clock_goes_on() {
        let t0 = Instant::now();
        let at = |ms: u64| t0 + Duration::from_millis(ms);
        let mut c = Clock::default();
        assert_eq!(c.accept(1000, at(0)), Ok(()));
        assert_eq!(c.accept(1050, at(50)), Ok(()));
        // +1e9 ms: dropped; the next normal sample is accepted.
        assert_eq!(c.accept(1_000_001_100, at(100)), Err(Reject::ClockJump));
        assert_eq!(c.accept(1150, at(150)), Ok(()));
        assert_eq!(c.accept(1150, at(160)), Err(Reject::ClockBackwards));
        assert_eq!(c.accept(900, at(170)), Err(Reject::ClockBackwards));
        assert_eq!(c.accept(1200, at(200)), Ok(()));
        // A faster vehicle clock (speed-up 10) is fine; a stall of the link too.
        assert_eq!(c.accept(1700, at(250)), Ok(()));
        assert_eq!(c.accept(31_700, at(3250)), Ok(()));
    }

    #[test]
    fn a_restarted_vehicle_clock_is_taken_after_a_steady_run() {
        let t0 = Instant::now();
        let at = |ms: u64| t0 + Duration::from_millis(ms);
        let mut c = Clock::default();
        assert_eq!(c.accept(500_000, at(0)), Ok(()));
        let mut accepted_at = None;
        for k in 0..30u64 {
            if c.accept(100 + 50 * k as u32, at(50 + 50 * k)).is_ok() {
                accepted_at.get_or_insert(k);
            }
        }
        assert_eq!(accepted_at, Some(CLOCK_REBASE_SAMPLES as u64 - 1));
    }
}
