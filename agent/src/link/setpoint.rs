//! The set-points the agent sends (SET_POSITION_TARGET_LOCAL_NED, mavlink.md 3.1): velocity
//! in the body frame or about a course heading ([`automaton::frame::CommandFrame`]), and
//! the GUIDED position target of the capture fallback. Every velocity passes
//! [`SetpointLimits::bound`](crate::telemetry::SetpointLimits::bound) first: anything
//! non-finite becomes a hover, the rest is clamped to the envelope.

use super::Link;
use anyhow::Result;
use mavlink::dialects::ardupilotmega::{
    MavFrame, MavMessage, PositionTargetTypemask, SET_POSITION_TARGET_LOCAL_NED_DATA,
};

/// SET_POSITION_TARGET_LOCAL_NED's mask for a position and a yaw (velocity, acceleration
/// and yaw rate ignored).
pub fn position_yaw_mask() -> PositionTargetTypemask {
    use PositionTargetTypemask as M;
    M::POSITION_TARGET_TYPEMASK_VX_IGNORE
        | M::POSITION_TARGET_TYPEMASK_VY_IGNORE
        | M::POSITION_TARGET_TYPEMASK_VZ_IGNORE
        | M::POSITION_TARGET_TYPEMASK_AX_IGNORE
        | M::POSITION_TARGET_TYPEMASK_AY_IGNORE
        | M::POSITION_TARGET_TYPEMASK_AZ_IGNORE
        | M::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
}

/// Farthest GUIDED position target from the vehicle, m: the capture fallback only ever
/// asks for a waypoint a few metres away.
pub const MAX_POSITION_TARGET_M: f64 = 20.0;

/// SET_POSITION_TARGET_LOCAL_NED's mask for a velocity and a yaw rate, with the yaw
/// angle too when `with_yaw` (position and acceleration ignored).
fn velocity_mask(with_yaw: bool) -> PositionTargetTypemask {
    use PositionTargetTypemask as M;
    let mask = M::POSITION_TARGET_TYPEMASK_X_IGNORE
        | M::POSITION_TARGET_TYPEMASK_Y_IGNORE
        | M::POSITION_TARGET_TYPEMASK_Z_IGNORE
        | M::POSITION_TARGET_TYPEMASK_AX_IGNORE
        | M::POSITION_TARGET_TYPEMASK_AY_IGNORE
        | M::POSITION_TARGET_TYPEMASK_AZ_IGNORE;
    if with_yaw {
        mask
    } else {
        mask | M::POSITION_TARGET_TYPEMASK_YAW_IGNORE
    }
}

/// The acceleration of a course-frame velocity command, NED (north, east), m/s^2: the
/// command (u, v) about a course heading `course_rad` turning at `r_rad_s` is the NED
/// velocity R(psi) (u, v), whose derivative is r R(psi) (-v, u) (a coordinated turn's
/// centripetal r x v). Straight trims have none.
pub fn turn_acceleration_ned(course_rad: f64, u: f64, v: f64, r_rad_s: f64) -> (f64, f64) {
    automaton::frame::ned_from_heading_frame(course_rad, -r_rad_s * v, r_rad_s * u)
}

impl Link {
    /// Body-frame velocity and yaw rate, the way ArduCopter takes them (frame 9, mask
    /// velocity + yaw rate). Bounded first.
    pub async fn velocity_body(&self, vx: f64, vy: f64, vz: f64, yaw_rate: f64) -> Result<()> {
        let [vx, vy, vz, yaw_rate] = self.bounded(vx, vy, vz, yaw_rate);
        // ArduCopter wants BODY_OFFSET_NED (9), not BODY_FRD.
        self.send_velocity(
            MavFrame::MAV_FRAME_BODY_OFFSET_NED,
            [vx, vy, vz],
            (None, yaw_rate),
            None,
        )
        .await
    }

    /// Course-frame velocity ([`automaton::frame::CommandFrame::Course`]): (u, v) along
    /// the course heading `course_rad` sent as NED velocity (MAV_FRAME_LOCAL_NED, mask
    /// velocity + yaw + yaw rate), the course heading as the yaw target and `r` as its
    /// rate feed-forward (ArduCopter's `set_yaw_angle_rate`). Bounded like
    /// [`Link::velocity_body`], in the course frame, before the rotation; a non-finite
    /// course is a hover. With `accel_ff`, the acceleration fields carry the commanded
    /// velocity's own derivative, [`turn_acceleration_ned`] (ArduCopter then flies
    /// `set_velaccel`: the feed-forward is added to its shaped correction, which alone is
    /// held to WPNAV_ACCEL; the lean-angle limit still holds).
    pub async fn velocity_course(
        &self,
        course_rad: f64,
        uvz: [f64; 3],
        r: f64,
        accel_ff: bool,
    ) -> Result<()> {
        let Some((v_ned, accel, r)) = self.course_ned(course_rad, uvz, r) else {
            return self.velocity_body(0.0, 0.0, 0.0, 0.0).await;
        };
        let yaw = automaton::frame::wrap_pi(course_rad);
        self.send_velocity(
            MavFrame::MAV_FRAME_LOCAL_NED,
            v_ned,
            (Some(yaw), r),
            accel_ff.then_some(accel),
        )
        .await
    }

    /// [`Link::velocity_course`] through the agent's own shaping (a `command_shaping`
    /// library, `crate::shaping`): the bounded NED command and its turn acceleration are
    /// `shaper`'s target at vehicle time `t_s` (from `measured`, the NED velocity, when it
    /// starts again), and the shaped velocity goes out with its acceleration.
    pub async fn velocity_course_shaped(
        &self,
        (course_rad, uvz, r): (f64, [f64; 3], f64),
        shaper: &mut crate::shaping::VelocityShaper,
        t_s: f64,
        measured: [f64; 2],
    ) -> Result<()> {
        let Some((v_ned, (an, ae), r)) = self.course_ned(course_rad, uvz, r) else {
            return self.velocity_body(0.0, 0.0, 0.0, 0.0).await;
        };
        let (vel, [sn, se]) = shaper.step(t_s, [v_ned[0], v_ned[1]], [an, ae], measured);
        let yaw = automaton::frame::wrap_pi(course_rad);
        let v_ned = [vel[0], vel[1], v_ned[2]];
        self.send_velocity(
            MavFrame::MAV_FRAME_LOCAL_NED,
            v_ned,
            (Some(yaw), r),
            Some((sn, se)),
        )
        .await
    }

    /// The course-frame command as NED: the bounded velocity (north, east, down), m/s, its
    /// turn acceleration (north, east), m/s^2, and the bounded rate; None (said) for a
    /// non-finite course.
    fn course_ned(
        &self,
        course_rad: f64,
        [u, v, vz]: [f64; 3],
        r: f64,
    ) -> Option<([f64; 3], (f64, f64), f64)> {
        if !course_rad.is_finite() {
            tracing::warn!("a non-finite course was replaced by a hover");
            return None;
        }
        let [u, v, vz, r] = self.bounded(u, v, vz, r);
        let (vn, ve) = automaton::frame::ned_from_heading_frame(course_rad, u, v);
        Some(([vn, ve, vz], turn_acceleration_ned(course_rad, u, v, r), r))
    }

    /// The velocity set-point through the envelope ([`SetpointLimits::bound`]).
    ///
    /// [`SetpointLimits::bound`]: crate::telemetry::SetpointLimits::bound
    fn bounded(&self, vx: f64, vy: f64, vz: f64, yaw_rate: f64) -> [f64; 4] {
        let (b, replaced) = self.limits.bound(vx, vy, vz, yaw_rate);
        if replaced {
            tracing::warn!("a non-finite set-point was replaced by a hover");
        }
        b
    }

    /// One velocity SET_POSITION_TARGET_LOCAL_NED. `time_boot_ms` echoes the vehicle time
    /// of the state the set-point answers (ArduPilot ignores the field; logs and the
    /// latency benchmark use it).
    async fn send_velocity(
        &self,
        frame: MavFrame,
        v: [f64; 3],
        (yaw_rad, yaw_rate): (Option<f64>, f64),
        accel_ned: Option<(f64, f64)>,
    ) -> Result<()> {
        use PositionTargetTypemask as M;
        let mut type_mask = velocity_mask(yaw_rad.is_some());
        if accel_ned.is_some() {
            // ArduCopter reads all three acceleration fields once any is not ignored.
            type_mask &= !(M::POSITION_TARGET_TYPEMASK_AX_IGNORE
                | M::POSITION_TARGET_TYPEMASK_AY_IGNORE
                | M::POSITION_TARGET_TYPEMASK_AZ_IGNORE);
        }
        let (afx, afy) = accel_ned.unwrap_or((0.0, 0.0));
        let time_boot_ms = self.read(|s| s.time_boot_ms()).unwrap_or(0);
        let msg = MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
            time_boot_ms,
            target_system: self.target(),
            target_component: 1,
            coordinate_frame: frame,
            type_mask,
            vx: v[0] as f32,
            vy: v[1] as f32,
            vz: v[2] as f32,
            afx: afx as f32,
            afy: afy as f32,
            yaw: yaw_rad.unwrap_or(0.0) as f32,
            yaw_rate: yaw_rate as f32,
            ..Default::default()
        });
        self.send(&msg).await
    }

    /// GUIDED position set-point (SET_POSITION_TARGET_LOCAL_NED, MAV_FRAME_LOCAL_NED,
    /// position and yaw; velocity, acceleration and yaw rate ignored): the autopilot's own
    /// position controller flies there. A target that is not finite, or farther than
    /// [`MAX_POSITION_TARGET_M`] from the vehicle, is not sent (a hover is, instead).
    pub async fn position_target(&self, t: crate::guidance::PositionTarget) -> Result<()> {
        self.position_target_within(t, MAX_POSITION_TARGET_M).await
    }

    /// [`Link::position_target`] for a target up to `max_m` from the vehicle: the
    /// characterization's repositioning to the start of a run, inside its safety box.
    pub async fn position_target_within(
        &self,
        t: crate::guidance::PositionTarget,
        max_m: f64,
    ) -> Result<()> {
        let here = self.read(|s| {
            let (_, north_m, east_m, _) = s.position()?;
            Some((north_m, east_m, s.time_boot_ms()?))
        });
        let finite = [t.north_m, t.east_m, t.alt_m, t.heading_rad]
            .iter()
            .all(|v| v.is_finite());
        let near = here.is_some_and(|(n, e, _)| (t.north_m - n).hypot(t.east_m - e) <= max_m);
        if !(finite && near) {
            tracing::warn!("a position target {t:?} was replaced by a hover");
            return self.velocity_body(0.0, 0.0, 0.0, 0.0).await;
        }
        let msg = MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
            time_boot_ms: here.map_or(0, |h| h.2),
            target_system: self.target(),
            target_component: 1,
            coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
            type_mask: position_yaw_mask(),
            x: t.north_m as f32,
            y: t.east_m as f32,
            z: -t.alt_m as f32,
            yaw: t.heading_rad as f32,
            ..Default::default()
        });
        self.send(&msg).await
    }
}

#[cfg(test)]
mod tests {
    use super::turn_acceleration_ned;

    #[test]
    fn a_turns_feed_forward_is_its_centripetal_acceleration_toward_the_inside() {
        // Course north, 4 m/s forward, turning right (clockwise) at 0.5 rad/s: 2 m/s^2 east.
        let (an, ae) = turn_acceleration_ned(0.0, 4.0, 0.0, 0.5);
        assert!(an.abs() < 1e-12 && (ae - 2.0).abs() < 1e-12, "{an} {ae}");
        // Course east, turning left: toward the north.
        let (an, ae) = turn_acceleration_ned(std::f64::consts::FRAC_PI_2, 4.0, 0.0, -0.5);
        assert!((an - 2.0).abs() < 1e-12 && ae.abs() < 1e-12, "{an} {ae}");
        // It is the derivative of the commanded NED velocity along the turn.
        let (psi, u, v, r, dt) = (0.7, 3.0, -0.5, 0.4, 1e-6);
        let vel = |p: f64| automaton::frame::ned_from_heading_frame(p, u, v);
        let (a, b) = (vel(psi), vel(psi + r * dt));
        let (an, ae) = turn_acceleration_ned(psi, u, v, r);
        assert!(((b.0 - a.0) / dt - an).abs() < 1e-5 && ((b.1 - a.1) / dt - ae).abs() < 1e-5);
        // Straight or hovering: none.
        assert_eq!(turn_acceleration_ned(1.0, 5.0, 0.0, 0.0), (0.0, 0.0));
    }
}
