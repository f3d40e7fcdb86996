//! MAVLink message ids by name, taken from the mavlink crate's own definitions
//! (`MessageData::ID`), for the commands that carry a message id as a float parameter
//! (MAV_CMD_SET_MESSAGE_INTERVAL, MAV_CMD_REQUEST_MESSAGE) and for the vehicle's streams.
//! No id is typed as a number anywhere else.

use mavlink::dialects::ardupilotmega::*;
use mavlink::MessageData;

pub const HEARTBEAT: u32 = HEARTBEAT_DATA::ID;
pub const SYS_STATUS: u32 = SYS_STATUS_DATA::ID;
pub const SYSTEM_TIME: u32 = SYSTEM_TIME_DATA::ID;
pub const GPS_RAW_INT: u32 = GPS_RAW_INT_DATA::ID;
pub const ATTITUDE: u32 = ATTITUDE_DATA::ID;
pub const LOCAL_POSITION_NED: u32 = LOCAL_POSITION_NED_DATA::ID;
pub const GLOBAL_POSITION_INT: u32 = GLOBAL_POSITION_INT_DATA::ID;
pub const MISSION_CURRENT: u32 = MISSION_CURRENT_DATA::ID;
pub const RC_CHANNELS: u32 = RC_CHANNELS_DATA::ID;
pub const VFR_HUD: u32 = VFR_HUD_DATA::ID;
pub const POSITION_TARGET_LOCAL_NED: u32 = POSITION_TARGET_LOCAL_NED_DATA::ID;
pub const BATTERY_STATUS: u32 = BATTERY_STATUS_DATA::ID;
pub const AUTOPILOT_VERSION: u32 = AUTOPILOT_VERSION_DATA::ID;
pub const EKF_STATUS_REPORT: u32 = EKF_STATUS_REPORT_DATA::ID;
pub const HOME_POSITION: u32 = HOME_POSITION_DATA::ID;
pub const EXTENDED_SYS_STATE: u32 = EXTENDED_SYS_STATE_DATA::ID;
pub const SERVO_OUTPUT_RAW: u32 = SERVO_OUTPUT_RAW_DATA::ID;

/// A message id as a command parameter (the protocol sends it as a float).
pub fn param(id: u32) -> f32 {
    id as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_the_common_dialect_numbers() {
        // common.xml: the numbers ground stations and ArduPilot use.
        assert_eq!(
            [
                HEARTBEAT,
                SYS_STATUS,
                ATTITUDE,
                LOCAL_POSITION_NED,
                GLOBAL_POSITION_INT
            ],
            [0, 1, 30, 32, 33]
        );
        assert_eq!(
            [MISSION_CURRENT, HOME_POSITION, EXTENDED_SYS_STATE],
            [42, 242, 245]
        );
        assert_eq!(param(HOME_POSITION), 242.0);
    }
}
