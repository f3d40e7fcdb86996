//! GUIDED targets as ArduCopter takes them: SET_POSITION_TARGET_LOCAL_NED (mask and frame
//! rules, the navigation limits on velocities and yaw rate), DO_REPOSITION, and the
//! position loop toward a target.

use super::*;

impl Vehicle {
    /// DO_REPOSITION (COMMAND_INT), as ArduCopter's `handle_command_int_do_reposition`: in
    /// GUIDED (or switching to it when param2 has MAV_DO_REPOSITION_FLAGS_CHANGE_MODE) fly
    /// to the point and hold there; param1 > 0 sets the speed, z NaN keeps the altitude.
    pub(super) fn reposition(&mut self, c: &COMMAND_INT_DATA) -> MavResult {
        use MavResult::*;
        let change_mode = (c.param2 as u32) & 1 != 0;
        if self.mode != Mode::Guided {
            if !change_mode {
                return MAV_RESULT_DENIED;
            }
            if self.set_mode(Mode::Guided).is_err() {
                return MAV_RESULT_FAILED;
            }
        }
        if !self.position_ok() || self.sim.on_ground {
            return MAV_RESULT_DENIED;
        }
        if c.x.unsigned_abs() > 900_000_000 || c.y.unsigned_abs() > 1_800_000_000 {
            return MAV_RESULT_DENIED;
        }
        let (north_m, east_m) = self.cfg.home.to_ned(c.x as f64 / 1e7, c.y as f64 / 1e7);
        let alt_m = if !c.z.is_finite() {
            self.est.altitude_m()
        } else {
            match c.frame {
                MavFrame::MAV_FRAME_GLOBAL | MavFrame::MAV_FRAME_GLOBAL_INT => {
                    c.z as f64 - self.cfg.home.alt_amsl_m
                }
                MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT
                | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT => c.z as f64,
                _ => return MAV_RESULT_DENIED,
            }
        };
        if c.param1.is_finite() && c.param1 > 0.0 {
            self.guided_speed_m_s = Some(c.param1 as f64);
        }
        self.nav = Nav::Position {
            north_m,
            east_m,
            alt_m,
            yaw: Yaw::Hold(self.est.yaw_rad),
        };
        MAV_RESULT_ACCEPTED
    }

    /// SET_POSITION_TARGET_LOCAL_NED as ArduCopter's GUIDED handles it (mavlink.md 3.2).
    pub(super) fn position_target(&mut self, t: &SET_POSITION_TARGET_LOCAL_NED_DATA) {
        if self.mode != Mode::Guided {
            return; // silently dropped outside guided modes
        }
        if self.sim.on_ground && !matches!(self.nav, Nav::Takeoff { .. }) {
            return; // ArduCopter ignores guided targets until it has taken off
        }
        let bits = t.type_mask.bits();
        let pos_ignore = bits & 0b111 != 0;
        let vel_ignore = bits & 0b111_000 != 0;
        let acc_ignore = bits & 0b111_000_000 != 0;
        let force_set = bits & 512 != 0;
        let yaw_ignore = bits & 1024 != 0;
        let rate_ignore = bits & 2048 != 0;
        #[allow(deprecated)]
        let body = match t.coordinate_frame {
            MavFrame::MAV_FRAME_LOCAL_NED | MavFrame::MAV_FRAME_LOCAL_OFFSET_NED => false,
            MavFrame::MAV_FRAME_BODY_NED | MavFrame::MAV_FRAME_BODY_OFFSET_NED => true,
            _ => {
                self.hold_here();
                return;
            }
        };
        let offset = t.coordinate_frame != MavFrame::MAV_FRAME_LOCAL_NED;
        let psi = self.est.yaw_rad;
        let (s, c) = psi.sin_cos();
        let rot = |x: f64, y: f64| {
            if body {
                (c * x - s * y, s * x + c * y)
            } else {
                (x, y)
            }
        };
        let vel = [t.vx as f64, t.vy as f64, t.vz as f64];
        if !vel_ignore && vel.iter().any(|v| !v.is_finite() || v.abs() > 1000.0) {
            self.hold_here();
            return;
        }
        let pos = [t.x as f64, t.y as f64, t.z as f64];
        if !pos_ignore && pos.iter().any(|v| !v.is_finite()) {
            self.hold_here();
            return;
        }
        if force_set && !acc_ignore {
            self.hold_here();
            return;
        }
        let yaw = if !yaw_ignore && t.yaw.is_finite() {
            let y = t.yaw as f64;
            Yaw::Angle(wrap_pi(if body { psi + y } else { y }))
        } else if !rate_ignore && t.yaw_rate.is_finite() {
            Yaw::Rate(self.limit_yaw_rate(t.yaw_rate as f64))
        } else {
            Yaw::Hold(psi)
        };
        let now = self.time_s();
        match (pos_ignore, vel_ignore) {
            (false, _) => {
                let (dn, de) = rot(pos[0], pos[1]);
                let (n, e, d) = if offset {
                    (
                        self.est.pos_ned_m[0] + dn,
                        self.est.pos_ned_m[1] + de,
                        self.est.pos_ned_m[2] + pos[2],
                    )
                } else {
                    (dn, de, pos[2])
                };
                self.nav = Nav::Position {
                    north_m: n,
                    east_m: e,
                    alt_m: -d,
                    yaw,
                };
            }
            (true, false) => {
                let (vn, ve) = self.limit_velocity_ne(rot(vel[0], vel[1]));
                let vd = self.limit_velocity_down(vel[2]);
                if matches!(self.nav, Nav::Takeoff { .. }) && self.sim.on_ground {
                    return;
                }
                if !matches!(self.nav, Nav::Velocity { .. }) {
                    self.h_cmd_m = self.est.altitude_m();
                }
                self.nav = Nav::Velocity {
                    vel_ned: Vector3::new(vn, ve, vd),
                    yaw,
                    since_s: now,
                };
            }
            (true, true) => {
                if !acc_ignore {
                    self.statustext(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        "Guided: acceleration-only targets are not simulated, stopping",
                    );
                }
                self.hold_here();
            }
        }
    }

    /// Guided velocity targets are limited the way ArduCopter's navigation limits them:
    /// horizontal speed at most WPNAV_SPEED (direction kept), so a finite but absurd
    /// target (999 m/s) flies at the navigation speed instead of the airframe's limit.
    fn limit_velocity_ne(&self, (vn, ve): (f64, f64)) -> (f64, f64) {
        let v_max = self.params.wpnav_speed_m_s();
        let v = vn.hypot(ve);
        if v > v_max {
            (vn * v_max / v, ve * v_max / v)
        } else {
            (vn, ve)
        }
    }

    /// Vertical velocity (down positive) within WPNAV_SPEED_UP and WPNAV_SPEED_DN.
    fn limit_velocity_down(&self, vd: f64) -> f64 {
        let up = self.params.wpnav_speed_up_m_s();
        let dn = self.params.wpnav_speed_dn_m_s();
        vd.clamp(-up, dn)
    }

    /// Yaw rate within ATC_RATE_Y_MAX (deg/s; 0 would mean no limit, as in ArduPilot).
    fn limit_yaw_rate(&self, r: f64) -> f64 {
        let max = self.params.yaw_rate_max_rad_s();
        if max > 0.0 {
            r.clamp(-max, max)
        } else {
            r
        }
    }

    /// Sqrt-controller position loop (ArduPilot AC_PosControl style): speed toward the
    /// target limited by the waypoint speed and by what the acceleration allows.
    pub(super) fn velocity_toward(&self, north_m: f64, east_m: f64) -> (f64, f64) {
        let v_max = self
            .guided_speed_m_s
            .unwrap_or(self.params.wpnav_speed_m_s());
        let a = self.params.wpnav_accel_m_s2();
        let dn = north_m - self.est.pos_ned_m[0];
        let de = east_m - self.est.pos_ned_m[1];
        let d = dn.hypot(de);
        if d < 1e-6 {
            return (0.0, 0.0);
        }
        let kp = POSITION_KP_1_S;
        let speed = (kp * d).min((2.0 * a * d).sqrt()).min(v_max);
        (dn / d * speed, de / d * speed)
    }

    pub(super) fn yaw_rate_for(&self, yaw: Yaw) -> f64 {
        match yaw {
            Yaw::Rate(r) => r,
            Yaw::Hold(h) | Yaw::Angle(h) => (1.0 * wrap_pi(h - self.est.yaw_rad)).clamp(-0.6, 0.6),
        }
    }
}
