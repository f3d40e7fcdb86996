//! Reaching a waypoint. A pass-through waypoint is reached on entering its radius (see
//! `Guidance::step_inner`); one that ends in hover (the last, a hold, a heading to turn to)
//! once the vehicle hovers inside it: slower than [`capture::CAPTURE_SETTLED_M_S`] and
//! turning slower than [`SETTLED_R_RAD_S`], whatever the table's trim. That is the stop a
//! user waits for, and how `tests/ardupilot.py::fly_auto` times ArduPilot's AUTO (its last
//! MISSION_ITEM_REACHED, then under 0.3 m/s). Until stop 44 the table's hover trim inside
//! the radius counted as reached: on ArduPilot's SITL the vehicle was then still moving at
//! up to 0.9 m/s (its response lags the library's by a few tenths of a second).
//!
//! The last few decimetres: a maneuver to hover that ends just outside the radius (the
//! SITL's stop from 5 m/s varies by +-0.3 m from run to run; a one-run library's deviation
//! is 0) left the table a hover-to-creep-to-hover pair, about 1 s for a few centimetres.
//! Within [`NUDGE_GAP_M`] of the radius, in the table's hover trim, the core instead
//! commands a slow velocity straight at the waypoint ([`nudge_speed_m_s`]), so that the
//! vehicle enters the radius already settled; once begun, up to [`NUDGE_KEEP_M`] out.
//! A nudge that makes no progress is the capture's to end ([`capture`]).
//!
//! `fly --stop-handover` (off by default) hands the stop itself to the autopilot: where the
//! table would start a maneuver into hover within [`HANDOVER_NEAR_M`] of a waypoint that
//! ends in hover, or once the vehicle coasts in hover trim there, or coasts inside the
//! radius, the core sends the autopilot's position target at the waypoint (a GUIDED
//! position set-point, which ArduPilot flies with its own acceleration and jerk limits, as
//! AUTO stops) until the vehicle hovers inside the radius. On ArduPilot's SITL the table's
//! stop from 3 m/s (maneuver 18) sometimes ended 0.5 m past where the library puts it,
//! still moving 0.3-0.4 m/s outward: the vehicle left the 1 m circle and the nudge brought
//! it back 1.5-2.5 s later (15 of 259 recorded flights).
//!
//! Never half-way through a maneuver: ArduCopter's switch from velocity to position
//! control (`ModeGuided::pos_control_start`, `AC_PosControl::init_NE_controller`) seeds
//! the velocity loop's integrator with the acceleration it is commanding at that moment.
//! Handed over 3 m out in the middle of the table's braking (stop 50), the vehicle went on
//! braking through zero, backed away to 1.7 m and came back over 4-6 s, until the capture
//! took it (7 captures in 24 seeded missions, against 3). Handed over before the braking
//! starts, and only once the vehicle flies its trim as characterized (ArduPilot done
//! shaping the last change of velocity), the integrator holds only the steady lean.

use super::*;

/// A waypoint that ends in hover is reached turning slower than this, rad/s (as
/// [`Guidance::nearest_trim`] weighs them, 0.1 rad/s counts like 0.3 m/s).
pub const SETTLED_R_RAD_S: f64 = 0.1;
/// In the table's hover trim at most this far outside the radius, the core nudges the
/// vehicle in, m.
pub const NUDGE_GAP_M: f64 = 0.5;
/// Once nudging, it goes on up to this far out, m: ArduPilot's velocity loop lags, so a
/// vehicle still drifting away when the nudge starts first goes on out by a few
/// centimetres (on the SITL from 0.27 to 0.31 m, where a single bound gave the waypoint
/// back to the table's creep, 2 s more).
pub const NUDGE_KEEP_M: f64 = 1.0;
/// The nudge's speed at the radius, m/s: under the settled speed, so that the vehicle is
/// reached as it enters.
pub const NUDGE_MIN_M_S: f64 = 0.2;
/// The nudge's gain on the gap, 1/s, and its largest speed, m/s.
pub const NUDGE_KP_1_S: f64 = 0.8;
pub const NUDGE_MAX_M_S: f64 = 0.5;
/// With `--stop-handover`, a maneuver into hover about to start (or coasting in hover) this
/// near a waypoint that ends in hover hands the stop to the autopilot, m.
pub const HANDOVER_NEAR_M: f64 = 8.0;

/// Whether the vehicle has stopped over the ground: [`capture::CAPTURE_SETTLED_M_S`] or
/// slower (the baselines' stop, which turn on the spot at their waypoints).
pub fn stopped(est: &Estimate) -> bool {
    est.u_m_s.hypot(est.v_m_s) <= capture::CAPTURE_SETTLED_M_S
}

/// Whether the vehicle hovers: [`stopped`] and turning slower than [`SETTLED_R_RAD_S`].
pub fn settled(est: &Estimate) -> bool {
    stopped(est) && est.r_rad_s.abs() <= SETTLED_R_RAD_S
}

/// The nudge's speed `gap_m` outside the radius, m/s: [`NUDGE_MIN_M_S`] at the radius,
/// rising by [`NUDGE_KP_1_S`] per metre of gap, at most [`NUDGE_MAX_M_S`]. From a gap g the
/// radius is entered after about ln(1 + kp g / v_min) / kp: 0.1 s from 2 cm, 1.0 s from
/// 0.3 m, 1.4 s from 0.5 m, plus the vehicle's lag.
pub fn nudge_speed_m_s(gap_m: f64) -> f64 {
    (NUDGE_MIN_M_S + NUDGE_KP_1_S * gap_m.max(0.0)).min(NUDGE_MAX_M_S)
}

impl<'a> Guidance<'a> {
    /// The end of a leg that ends in hover, in the table's trim `q` at distance `d` (no
    /// hold running): reached once the vehicle hovers inside the radius, also under a
    /// maneuver; coasting in hover trim inside it but still moving, hover on; coasting in
    /// hover trim just outside, the nudge. None: the table (or the running maneuver) goes on.
    pub(super) fn hover_end(
        &mut self,
        est: &Estimate,
        (q, d): (usize, f64),
        start: &LegStart<'a>,
    ) -> Option<Output> {
        let hover = self.lib.hover;
        let leg = self.legs[self.leg];
        if self.passes() || matches!(self.phase, Phase::Holding { .. }) {
            return None;
        }
        let inside = d <= leg.radius_m;
        if inside && settled(est) {
            self.phase = Phase::Coast;
            self.trim = Some(hover);
            if self.reached_this_step {
                // Reached on the next step: hover until then.
                return Some(self.coast_output(hover, hover, d, 0.0));
            }
            return Some(self.reach(est, d, start.t_s, start.prediction(None)));
        }
        if self.stop_handover {
            // Never in the middle of a maneuver: ArduPilot's switch to its position
            // controller seeds the velocity loop's integrator with the acceleration it is
            // flying then (module doc).
            let coasting = matches!(self.phase, Phase::Coast) && self.on_trim(est, q);
            self.stopping |= coasting && (inside || (d <= HANDOVER_NEAR_M && q == hover));
            if self.stopping {
                return Some(self.stop_output(est, d));
            }
        }
        if !matches!(self.phase, Phase::Coast) || q != hover {
            return None;
        }
        if inside {
            return Some(self.coast_output(hover, hover, d, 0.0));
        }
        let gap = d - leg.radius_m;
        let bound = if self.nudging {
            NUDGE_KEEP_M
        } else {
            NUDGE_GAP_M
        };
        self.nudging = gap <= bound;
        self.nudging.then(|| self.nudge_output(est, d, gap))
    }

    /// Hands the stop at waypoints that end in hover to the autopilot's position
    /// controller (`fly --stop-handover`; module doc).
    pub fn with_stop_handover(mut self, on: bool) -> Self {
        self.stop_handover = on;
        self
    }

    /// Whether the table's next maneuver `p`, `d` from the waypoint, is a stop to hand over
    /// (`fly --stop-handover`): into hover, at a waypoint that ends in hover, within
    /// [`HANDOVER_NEAR_M`], the vehicle on the maneuver's start trim. Handed over as it
    /// would start, before ArduPilot's velocity shaping has begun to brake.
    pub(super) fn hands_over_stop(&self, est: &Estimate, p: usize, d: f64) -> bool {
        self.stop_handover
            && !self.passes()
            && self.lib.to_of(p) == self.lib.hover
            && d <= HANDOVER_NEAR_M
            && self.on_trim(est, self.lib.from_of(p))
    }

    /// Whether the vehicle flies trim `q` as characterized, within
    /// [`capture::CAPTURE_SETTLED_M_S`]: ArduPilot has finished shaping the last change of
    /// velocity, so its commanded acceleration (what a switch to position control seeds
    /// its integrator with) is the trim's own. After a course step the vehicle can still be
    /// turning its velocity for a second while the automaton coasts (on the SITL, random
    /// seed 9 mission 17: 0.55 to 1.18 m/s sideways, handed over, 1.5 m past and back).
    fn on_trim(&self, est: &Estimate, q: usize) -> bool {
        let t = &self.lib.trims[q];
        (est.u_m_s - t.u).hypot(est.v_m_s - t.v) <= capture::CAPTURE_SETTLED_M_S
    }

    /// The stop handed over: the position target at the active waypoint.
    pub(super) fn stop_output(&self, est: &Estimate, d: f64) -> Output {
        self.position_target_output(est, d, Activity::Stop)
    }

    /// The autopilot's position target at the active waypoint, at its altitude, heading
    /// held (the capture and the stop handed over), with the in-process stand-in velocity
    /// for vehicles that take velocity only ([`capture::stand_in_velocity`]).
    fn position_target_output(&self, est: &Estimate, d: f64, activity: Activity) -> Output {
        let leg = self.legs[self.leg];
        let uv = capture::stand_in_velocity(
            leg.north_m - est.north_m,
            leg.east_m - est.east_m,
            est.heading_rad,
        );
        Output {
            position_target: Some(PositionTarget {
                north_m: leg.north_m,
                east_m: leg.east_m,
                alt_m: leg.alt_m,
                heading_rad: est.heading_rad,
            }),
            ..self.velocity_output(uv, activity, d, f64::NAN)
        }
    }

    /// The nudge: a velocity straight at the waypoint, [`nudge_speed_m_s`] for the gap.
    fn nudge_output(&self, est: &Estimate, d: f64, gap_m: f64) -> Output {
        let leg = self.legs[self.leg];
        let speed_m_s = nudge_speed_m_s(gap_m);
        let per_m = speed_m_s / d.max(1e-6);
        let (vn, ve) = (
            per_m * (leg.north_m - est.north_m),
            per_m * (leg.east_m - est.east_m),
        );
        let uv = automaton::frame::heading_frame_from_ned(est.heading_rad, vn, ve);
        self.velocity_output(uv, Activity::Nudge, d, gap_m / speed_m_s)
    }

    /// A velocity set-point (forward, right, m/s) at the active leg's altitude, no turn.
    fn velocity_output(
        &self,
        (u, v): (f64, f64),
        activity: Activity,
        d: f64,
        ttg_s: f64,
    ) -> Output {
        Output {
            setpoint: Setpoint {
                u_m_s: u,
                v_m_s: v,
                alt_m: self.legs[self.leg].alt_m,
                r_rad_s: 0.0,
            },
            activity,
            leg: self.leg,
            distance_m: d,
            time_to_go_s: ttg_s,
            reached: None,
            position_target: None,
            course_step_rad: 0.0,
        }
    }

    /// The leg is reached: record it, then hold or go on to the next leg.
    pub(super) fn reach(
        &mut self,
        est: &Estimate,
        d: f64,
        t0: f64,
        predicted: (f64, f64),
    ) -> Output {
        let leg = self.legs[self.leg];
        let captured = self.capture.fallen_back();
        let pass_table = self.passes() && self.pass_table().is_some();
        self.captures += captured as usize;
        self.capture = capture::CaptureWatch::default();
        let result = LegResult {
            index: self.leg,
            flown_time_s: est.t_s - t0,
            predicted_time_s: predicted.0,
            time_to_go_at_start_s: predicted.1,
            error_m: d,
            captured,
            pass_table,
            aim_peak_m_s: std::mem::take(&mut self.aim_peak_m_s),
        };
        let heading = self.hold_headings.get(self.leg).copied().flatten();
        if leg.hold_s > 0.0 || heading.is_some() {
            self.hold_heading = heading.map(|g| {
                let target = if g.relative {
                    est.heading_rad + g.angle_rad
                } else {
                    g.angle_rad
                };
                let fastest = self.lib.trims.iter().map(|t| t.r.abs()).fold(0.0, f64::max);
                let rate = g.rate_rad_s.unwrap_or(HOLD_TURN_RATE_MAX.min(fastest));
                (target, if rate > 0.0 { rate } else { HOLD_TURN_RATE_MAX })
            });
            self.phase = Phase::Holding {
                until_s: est.t_s + leg.hold_s,
            };
        } else {
            self.start_leg(self.leg + 1);
        }
        self.reached_this_step = true;
        let mut out = self.step_inner(est);
        out.reached = Some(result);
        out
    }

    /// Under the capture fallback: the position set-point at the waypoint, reached inside
    /// its radius, once settled ([`capture::CAPTURE_SETTLED_M_S`]) unless it is passed
    /// through; the table's trim is hover from then on.
    pub(super) fn capture_step(
        &mut self,
        est: &Estimate,
        d: f64,
        t0: f64,
        predicted: (f64, f64),
    ) -> Output {
        let leg = self.legs[self.leg];
        self.phase = Phase::Coast;
        self.trim = Some(self.lib.hover);
        if d <= leg.radius_m && (self.passes() || settled(est)) && !self.reached_this_step {
            return self.reach(est, d, t0, predicted);
        }
        self.position_target_output(est, d, Activity::Capture)
    }
}
