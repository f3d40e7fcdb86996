//! Navigation: the velocity-control-system command for the current guidance state
//! (take-off, guided targets, loiter, RTL, land), as ArduCopter's modes fly them.

use super::*;

impl Vehicle {
    /// The command to the velocity control system for the current guidance state.
    pub(super) fn guidance(&mut self) -> Option<VelocityCommand> {
        let now = self.time_s();
        let h = self.est.altitude_m();
        let (vel_ned, r) = match self.nav {
            Nav::Ground => return None,
            Nav::Takeoff {
                alt_m,
                north_m,
                east_m,
                yaw,
            } => {
                if h >= alt_m - 0.5 {
                    self.nav = Nav::Hold {
                        north_m,
                        east_m,
                        yaw: Yaw::Hold(yaw),
                    };
                }
                self.h_cmd_m = alt_m;
                (
                    self.velocity_toward(north_m, east_m),
                    self.yaw_rate_for(Yaw::Hold(yaw)),
                )
            }
            Nav::Hold {
                north_m,
                east_m,
                yaw,
            } => (
                self.velocity_toward(north_m, east_m),
                self.yaw_rate_for(yaw),
            ),
            Nav::Brake { vel_ne, yaw } => {
                let a = self.params.wpnav_accel_m_s2();
                let speed = vel_ne.0.hypot(vel_ne.1);
                let slower = (speed - a * DT_S).max(0.0);
                let k = if speed > 0.0 { slower / speed } else { 0.0 };
                let vel_ne = (vel_ne.0 * k, vel_ne.1 * k);
                self.nav = if slower == 0.0 && self.est.vel_ned_m_s.xy().norm() < BRAKE_ABOVE_M_S {
                    Nav::Hold {
                        north_m: self.est.pos_ned_m[0],
                        east_m: self.est.pos_ned_m[1],
                        yaw: Yaw::Hold(yaw),
                    }
                } else {
                    Nav::Brake { vel_ne, yaw }
                };
                (vel_ne, self.yaw_rate_for(Yaw::Hold(yaw)))
            }
            Nav::Velocity {
                vel_ned,
                yaw,
                since_s,
            } => {
                let timeout = self.params.guided_timeout_s();
                if now - since_s > timeout {
                    // GUID_TIMEOUT: come to a stop and hold there.
                    self.hold_here();
                    return self.guidance();
                }
                self.h_cmd_m -= vel_ned[2] * DT_S;
                self.h_cmd_m = self.h_cmd_m.clamp(h - 2.0, h + 2.0);
                ((vel_ned[0], vel_ned[1]), self.yaw_rate_for(yaw))
            }
            Nav::Position {
                north_m,
                east_m,
                alt_m,
                yaw,
            } => {
                self.h_cmd_m = alt_m;
                (
                    self.velocity_toward(north_m, east_m),
                    self.yaw_rate_for(yaw),
                )
            }
            Nav::RtlClimb {
                alt_m,
                north_m,
                east_m,
                yaw,
            } => {
                self.h_cmd_m = alt_m;
                if (h - alt_m).abs() < 0.5 {
                    self.nav = Nav::RtlReturn { alt_m };
                }
                (
                    self.velocity_toward(north_m, east_m),
                    self.yaw_rate_for(Yaw::Hold(yaw)),
                )
            }
            Nav::RtlReturn { alt_m } => {
                self.h_cmd_m = alt_m;
                let d = self.est.pos_ned_m.xy().norm();
                if d < 0.5 && self.est.vel_ned_m_s.xy().norm() < 0.3 {
                    self.start_land();
                }
                let bearing = (-self.est.pos_ned_m[1]).atan2(-self.est.pos_ned_m[0]);
                let yaw = if d > 2.0 {
                    Yaw::Angle(bearing)
                } else {
                    Yaw::Hold(self.est.yaw_rad)
                };
                (self.velocity_toward(0.0, 0.0), self.yaw_rate_for(yaw))
            }
            Nav::Land {
                north_m,
                east_m,
                yaw,
            } => {
                let rate = if self.sim.height_m() > 10.0 {
                    self.params.wpnav_speed_dn_m_s()
                } else {
                    self.params.land_speed_m_s()
                };
                // With K_h = 1 1/s, a target `rate` metres below gives a descent at `rate`.
                self.h_cmd_m = h - rate;
                (
                    self.velocity_toward(north_m, east_m),
                    self.yaw_rate_for(Yaw::Hold(yaw)),
                )
            }
        };
        let (s, c) = self.est.yaw_rad.sin_cos();
        Some(VelocityCommand {
            u_m_s: c * vel_ned.0 + s * vel_ned.1,
            v_m_s: -s * vel_ned.0 + c * vel_ned.1,
            h_m: self.h_cmd_m,
            r_rad_s: r,
        })
    }
}
