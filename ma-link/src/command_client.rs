//! The command protocol's sender side (mavlink.io "Command Protocol"), as a ground station
//! runs it: COMMAND_LONG, resent every [`RESEND_INTERVAL`] with `confirmation` counting the
//! retransmissions, until a COMMAND_ACK for the same command addressed to us comes. A
//! MAV_RESULT_IN_PROGRESS answer stops the resends (the vehicle has the command) and waits
//! for the final result. A synchronous state machine like `mission_client`: the caller
//! sends what [`Command::request`] returns, waits up to its timeout feeding every
//! COMMAND_ACK to [`Command::accept`], and asks again until its own deadline. No I/O here.
//!
//! ArduPilot answers every COMMAND_LONG with a COMMAND_ACK whose `target_system` and
//! `target_component` are the sender's (GCS_MAVLINK::handle_command_long_packet): an ACK
//! addressed to another ground station on the same link is not ours. An ACK without the
//! MAVLink 2 extension fields (target 0) is taken as ours.

use std::time::Duration;

use mavlink::dialects::ardupilotmega::*;

/// How long to wait for an ACK before resending (the spec's and MAVSDK's order of
/// magnitude; ArduPilot answers within a scheduler tick).
pub const RESEND_INTERVAL: Duration = Duration::from_secs(1);

/// One command in flight.
#[derive(Debug, Clone)]
pub struct Command {
    msg: COMMAND_LONG_DATA,
    /// Our own ids, to recognise the ACKs addressed to us.
    own_system: u8,
    own_component: u8,
    sent: u32,
    in_progress: bool,
    result: Option<MavResult>,
}

impl Command {
    /// `command` with `params` for the vehicle's (target_system, target_component), sent
    /// by (own_system, own_component).
    pub fn new(
        (target_system, target_component): (u8, u8),
        (own_system, own_component): (u8, u8),
        command: MavCmd,
        params: [f32; 7],
    ) -> Command {
        Command {
            msg: COMMAND_LONG_DATA {
                param1: params[0],
                param2: params[1],
                param3: params[2],
                param4: params[3],
                param5: params[4],
                param6: params[5],
                param7: params[6],
                command,
                target_system,
                target_component,
                confirmation: 0,
            },
            own_system,
            own_component,
            sent: 0,
            in_progress: false,
            result: None,
        }
    }

    /// The message to send now (None once the vehicle said it is in progress: then only
    /// wait) and how long to wait for the answer.
    pub fn request(&mut self) -> (Option<MavMessage>, Duration) {
        if self.in_progress {
            return (None, RESEND_INTERVAL);
        }
        let mut m = self.msg.clone();
        // Each retransmission increments `confirmation` (0 for the first).
        m.confirmation = self.sent.min(255) as u8;
        self.sent += 1;
        (Some(MavMessage::COMMAND_LONG(m)), RESEND_INTERVAL)
    }

    /// Feeds a COMMAND_ACK; true if it is the final answer to this command.
    pub fn accept(&mut self, ack: &COMMAND_ACK_DATA) -> bool {
        let ours = (ack.target_system == 0 || ack.target_system == self.own_system)
            && (ack.target_component == 0 || ack.target_component == self.own_component);
        if !ours || ack.command != self.msg.command || self.result.is_some() {
            return false;
        }
        if ack.result == MavResult::MAV_RESULT_IN_PROGRESS {
            self.in_progress = true;
            return false;
        }
        self.result = Some(ack.result);
        true
    }

    /// The vehicle's answer, once it came.
    pub fn result(&self) -> Option<MavResult> {
        self.result
    }

    /// COMMAND_LONGs sent so far.
    pub fn sent(&self) -> u32 {
        self.sent
    }

    pub fn command(&self) -> MavCmd {
        self.msg.command
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ARM: MavCmd = MavCmd::MAV_CMD_COMPONENT_ARM_DISARM;

    fn ack(command: MavCmd, result: MavResult, target: (u8, u8)) -> COMMAND_ACK_DATA {
        COMMAND_ACK_DATA {
            command,
            result,
            target_system: target.0,
            target_component: target.1,
            ..Default::default()
        }
    }

    #[test]
    fn resends_count_confirmations_until_our_ack_comes() {
        let mut c = Command::new((1, 1), (255, 190), ARM, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        for k in 0..3u8 {
            let (m, wait) = c.request();
            match m {
                Some(MavMessage::COMMAND_LONG(l)) => {
                    assert_eq!((l.confirmation, l.command, l.target_system), (k, ARM, 1));
                    assert_eq!(l.param1, 1.0);
                }
                other => panic!("{other:?}"),
            }
            assert_eq!(wait, RESEND_INTERVAL);
        }
        // Another command's ACK, and our command's ACK to another ground station: ignored.
        let accepted = MavResult::MAV_RESULT_ACCEPTED;
        assert!(!c.accept(&ack(MavCmd::MAV_CMD_NAV_TAKEOFF, accepted, (255, 190))));
        assert!(!c.accept(&ack(ARM, accepted, (254, 190))));
        assert_eq!(c.result(), None);
        // A MAVLink 1 ACK (no target fields) is ours.
        assert!(c.accept(&ack(
            ARM,
            MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
            (0, 0)
        )));
        assert_eq!(c.result(), Some(MavResult::MAV_RESULT_TEMPORARILY_REJECTED));
        assert!(
            !c.accept(&ack(ARM, accepted, (255, 190))),
            "the first answer stands"
        );
        assert_eq!(c.sent(), 3);
    }

    #[test]
    fn in_progress_stops_the_resends_until_the_final_answer() {
        let mut c = Command::new((1, 1), (255, 190), ARM, [0.0; 7]);
        assert!(c.request().0.is_some());
        assert!(!c.accept(&ack(ARM, MavResult::MAV_RESULT_IN_PROGRESS, (255, 190))));
        assert!(c.request().0.is_none(), "in progress: wait, do not resend");
        assert!(c.accept(&ack(ARM, MavResult::MAV_RESULT_FAILED, (255, 190))));
        assert_eq!(
            (c.result(), c.sent()),
            (Some(MavResult::MAV_RESULT_FAILED), 1)
        );
    }
}
