//! The payload commands a mission sends (servo, relay, camera, mount, ROI, gripper),
//! answered as ArduCopter's trad-heli SITL answers them with `copter-heli.parm` defaults
//! (measured over COMMAND_LONG and COMMAND_INT, disarmed and in GUIDED: the same): no
//! camera (CAM1_TYPE 0), no mount (MNT1_TYPE 0), no gripper (GRIP_ENABLE 0), relay 1 on
//! (RELAY1_FUNCTION 1), SERVO9-16 without a function.
//!
//! - DO_SET_SERVO, DO_REPEAT_SERVO: ACCEPTED on a channel without a function, which then
//!   outputs the PWM (SERVO_OUTPUT_RAW); FAILED on the helicopter's own channels (swash
//!   1-3, tail 4, rotor speed 8: `ServoRelayEvents::do_set_servo` refuses a channel with a
//!   function) and outside 1-16.
//! - DO_SET_RELAY, DO_REPEAT_RELAY: ACCEPTED for relay 0 (the first, RELAY1_FUNCTION 1),
//!   FAILED for relays not configured.
//! - DO_DIGICAM_CONTROL, DO_DIGICAM_CONFIGURE, DO_SET_CAM_TRIGG_DIST, DO_SET_ROI,
//!   DO_SET_ROI_LOCATION, DO_SET_ROI_NONE: ACCEPTED (the camera library takes them with no
//!   camera; ROI is the vehicle's own yaw).
//! - DO_MOUNT_CONTROL, DO_GIMBAL_MANAGER_PITCHYAW, DO_GRIPPER, SET_CAMERA_FOCUS,
//!   IMAGE_START/STOP_CAPTURE, VIDEO_START/STOP_CAPTURE: FAILED (no such device).
//! - SET_CAMERA_ZOOM: UNSUPPORTED.

use mavlink::dialects::ardupilotmega::*;

/// Servo output channels (SERVO_OUTPUT_RAW carries 16).
pub const SERVO_CHANNELS: usize = 16;
/// The trad-heli's channels with a function (copter-heli.parm: swashplate servos 1-3,
/// tail 4, rotor speed controller 8).
const HELI_CHANNELS: [usize; 5] = [1, 2, 3, 4, 8];

/// Payload state: what the commands above set.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Payload {
    /// PWM, µs, per channel (index 0 is SERVO1); 0 for an output never set.
    pub servo_pwm: [u16; SERVO_CHANNELS],
    /// Relay 0's state.
    pub relay_on: bool,
    /// DO_DIGICAM_CONTROL shots taken.
    pub camera_shots: u32,
}

impl Payload {
    /// The answer to a payload command; None: not a payload command.
    pub fn command(&mut self, cmd: MavCmd, p: [f32; 7]) -> Option<MavResult> {
        use MavCmd::*;
        use MavResult::*;
        Some(match cmd {
            MAV_CMD_DO_SET_SERVO | MAV_CMD_DO_REPEAT_SERVO => {
                let channel = p[0] as usize;
                let pwm = p[1];
                if !(1..=SERVO_CHANNELS).contains(&channel)
                    || HELI_CHANNELS.contains(&channel)
                    || !(0.0..=u16::MAX as f32).contains(&pwm)
                {
                    MAV_RESULT_FAILED
                } else {
                    self.servo_pwm[channel - 1] = pwm as u16;
                    MAV_RESULT_ACCEPTED
                }
            }
            MAV_CMD_DO_SET_RELAY | MAV_CMD_DO_REPEAT_RELAY => {
                if p[0] as i32 == 0 {
                    if cmd == MAV_CMD_DO_SET_RELAY {
                        self.relay_on = p[1] != 0.0;
                    }
                    MAV_RESULT_ACCEPTED
                } else {
                    MAV_RESULT_FAILED
                }
            }
            MAV_CMD_DO_DIGICAM_CONTROL => {
                // param5 "shoot" (1: take a picture).
                if p[4] == 1.0 {
                    self.camera_shots += 1;
                }
                MAV_RESULT_ACCEPTED
            }
            MAV_CMD_DO_DIGICAM_CONFIGURE
            | MAV_CMD_DO_SET_CAM_TRIGG_DIST
            | MAV_CMD_DO_SET_ROI
            | MAV_CMD_DO_SET_ROI_LOCATION
            | MAV_CMD_DO_SET_ROI_NONE => MAV_RESULT_ACCEPTED,
            MAV_CMD_DO_MOUNT_CONTROL
            | MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW
            | MAV_CMD_DO_GRIPPER
            | MAV_CMD_SET_CAMERA_FOCUS
            | MAV_CMD_IMAGE_START_CAPTURE
            | MAV_CMD_IMAGE_STOP_CAPTURE
            | MAV_CMD_VIDEO_START_CAPTURE
            | MAV_CMD_VIDEO_STOP_CAPTURE => MAV_RESULT_FAILED,
            MAV_CMD_SET_CAMERA_ZOOM => MAV_RESULT_UNSUPPORTED,
            _ => return None,
        })
    }

    /// SERVO_OUTPUT_RAW of the payload channels (`time_usec` is vehicle time).
    pub fn servo_output_raw(&self, time_usec: u32) -> MavMessage {
        let s = &self.servo_pwm;
        MavMessage::SERVO_OUTPUT_RAW(SERVO_OUTPUT_RAW_DATA {
            time_usec,
            port: 0,
            servo1_raw: s[0],
            servo2_raw: s[1],
            servo3_raw: s[2],
            servo4_raw: s[3],
            servo5_raw: s[4],
            servo6_raw: s[5],
            servo7_raw: s[6],
            servo8_raw: s[7],
            servo9_raw: s[8],
            servo10_raw: s[9],
            servo11_raw: s[10],
            servo12_raw: s[11],
            servo13_raw: s[12],
            servo14_raw: s[13],
            servo15_raw: s[14],
            servo16_raw: s[15],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn answers_as_the_sitl() {
        let mut p = Payload::default();
        let servo = |ch: f32, pwm: f32| [ch, pwm, 0.0, 0.0, 0.0, 0.0, 0.0];
        let r = p.command(MavCmd::MAV_CMD_DO_SET_SERVO, servo(9.0, 1700.0));
        assert_eq!(r, Some(MavResult::MAV_RESULT_ACCEPTED));
        assert_eq!(p.servo_pwm[8], 1700);
        // The swashplate's channel is the helicopter's own.
        let r = p.command(MavCmd::MAV_CMD_DO_SET_SERVO, servo(1.0, 1700.0));
        assert_eq!(r, Some(MavResult::MAV_RESULT_FAILED));
        assert_eq!(p.servo_pwm[0], 0);
        let r = p.command(MavCmd::MAV_CMD_DO_MOUNT_CONTROL, [0.0; 7]);
        assert_eq!(r, Some(MavResult::MAV_RESULT_FAILED));
        let r = p.command(MavCmd::MAV_CMD_SET_CAMERA_ZOOM, [0.0; 7]);
        assert_eq!(r, Some(MavResult::MAV_RESULT_UNSUPPORTED));
        let shoot = [0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0];
        let r = p.command(MavCmd::MAV_CMD_DO_DIGICAM_CONTROL, shoot);
        assert_eq!(
            (r, p.camera_shots),
            (Some(MavResult::MAV_RESULT_ACCEPTED), 1)
        );
        assert_eq!(p.command(MavCmd::MAV_CMD_NAV_TAKEOFF, [0.0; 7]), None);
        match p.servo_output_raw(5) {
            MavMessage::SERVO_OUTPUT_RAW(m) => assert_eq!(m.servo9_raw, 1700),
            other => panic!("{other:?}"),
        }
    }
}
